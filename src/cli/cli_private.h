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
    size_t memory_limit;          /* bytes one object may allocate (--memory-limit MB); 0 = no cap */
    size_t max_memory;            /* --max-memory in bytes; 0 = not given */
    const char *label_names_path; /* --label-names FILE, or NULL */
    const char *names_list;       /* --names L=NAME,..., or NULL */
    const char *world;            /* --world: "RAS" or "LPS", or NULL (the input's own frame) */
    cog_label_names given;        /* the names of --label-names, then --names over them */
    int64_t min_island;           /* --min-island N: components under N voxels relabelled; 0 = not given */
} cli_input_options;

void cli_input_options_init(cli_input_options *o);
void cli_input_options_free(cli_input_options *o);
/* Reads --label-names and parses --names into o->given, once for all
 * inputs; prints the sentence and returns COG_EXIT_FAILED (a bad names
 * file) or COG_EXIT_USAGE (a bad --names), else COG_EXIT_OK. */
int cli_input_options_load(cli_input_options *o);

/* If argv[*i] is an input option, consumes it (and its value) and returns
 * 1; returns 0 if it is not one; -1 after printing a usage error. */
int cli_parse_input_option(cli_input_options *o, int argc, char **argv, int *i);

/* Bytes one conversion may use at its peak when `jobs` run at once: the
 * smaller of --max-memory and the memory available (the system's
 * MemAvailable, the cgroup's limit less its usage), shared among the
 * jobs; 0 if neither is known. */
size_t cli_memory_budget(const cli_input_options *o, int jobs);

/* The first option of o that only a label image takes (its voxels'
 * spacing and origin, a palette, thresholds, a raw layout, flattened
 * layers, --min-island), as written on the command line, or NULL: an
 * input mesh refuses them. */
const char *cli_image_only_option(const cli_input_options *o);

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

/* What the labels of one input are called and which world frame its mesh
 * is in (names.c): the input's own names (3D Slicer segments, palette
 * names) with --label-names and --names over them, the names given for
 * labels the input does not have, and the frame, converted by --world. */
typedef struct cli_labels {
    cog_image_meta meta;         /* what the reader found */
    cog_label_names names;       /* the names every output uses */
    int32_t nabsent;             /* named labels absent from the image: */
    const cog_label_name_entry **absent; /* [nabsent], entries of names */
    char frame[32];              /* the output's frame ("" = none) */
    char frame_source[400];      /* what said so, or why there is none */
    char converted_from[32];     /* the input's frame where --world moved the mesh, else "" */
} cli_labels;

/* cog_read_labels_meta, then the names and the frame; *g is the grid
 * (NULL on failure, with the sentence in ctx). */
cog_status cli_labels_read(cog_context *ctx, const char *input, const cli_input_options *in, cog_labelgrid **g,
                           cli_labels *l);
void cli_labels_free(cli_labels *l);
/* Moves m into the frame --world asked for (nothing without it). */
cog_status cli_labels_convert(cog_context *ctx, const cli_labels *l, cog_mesh *m);
/* "note: ..." lines on stderr: names of absent labels, what the reader did. */
void cli_labels_notes(const char *input, const cli_labels *l);
/* JSON members (each line starting with two spaces, ending with ",\n"):
 * "world_frame": {...}, "label_names": {...}. */
void cli_labels_json(FILE *f, const cli_labels *l);
/* The box of voxel centres of g in the output's frame. */
void cli_labels_box(const cli_labels *l, const cog_labelgrid *g, double lo[3], double hi[3]);

/* Parses the value of --min-island: a whole number of voxels, at least 1.
 * Prints the error naming the option. */
bool cli_parse_min_island(const char *s, int64_t *out);

int cli_info(int argc, char **argv);
/* argv[0] is the first argument after the program name. */
int cli_mesh(int argc, char **argv);
void cli_mesh_usage(FILE *f);

#endif
