/*
 * cli_private.h: what the files of the cogmesh executable share: parsing of
 * the options common to every command, and the exit codes.
 */
#ifndef COG_CLI_PRIVATE_H
#define COG_CLI_PRIVATE_H

#include "cogmesh.h"
#include "cogmesh_io.h"

#include <stdbool.h>
#include <stdio.h>

enum {
    COG_EXIT_OK = 0,
    COG_EXIT_FAILED = 1,   /* an input could not be converted */
    COG_EXIT_USAGE = 2     /* bad command line */
};

/* Options every command that reads an input accepts. */
typedef struct cli_input_options {
    cog_read_options read;
    size_t memory_limit;        /* bytes one object may allocate (--memory-limit MB); 0 = no cap */
    size_t max_memory;          /* --max-memory in bytes; 0 = not given */
} cli_input_options;

void cli_input_options_init(cli_input_options *o);

/* If argv[*i] is an input option, consumes it (and its value) and returns
 * 1; returns 0 if it is not one; -1 after printing a usage error. */
int cli_parse_input_option(cli_input_options *o, int argc, char **argv, int *i);

/* Bytes one conversion may use at its peak when `jobs` run at once: the
 * smaller of --max-memory and the memory available (the system's
 * MemAvailable, the cgroup's limit less its usage), shared among the
 * jobs; 0 if neither is known. */
size_t cli_memory_budget(const cli_input_options *o, int jobs);

/* Prints "cogmesh: <sentence>" on stderr. */
void cli_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Parses "A,B,C" (n numbers, or one number for all when allow_one) into
 * v[n]; positive requires > 0. Prints the error naming opt. */
bool cli_parse_doubles(const char *opt, const char *s, int n, bool allow_one, bool positive, double *v);
bool cli_parse_ints(const char *opt, const char *s, int n, int32_t *v);

/* Writes s as a JSON string literal (quoted, escaped). */
void cli_json_string(FILE *f, const char *s);

/* Monotonic clock in seconds. */
double cli_now(void);

int cli_info(int argc, char **argv);
/* argv[0] is the first argument after the program name. */
int cli_mesh(int argc, char **argv);
void cli_mesh_usage(FILE *f);

#endif
