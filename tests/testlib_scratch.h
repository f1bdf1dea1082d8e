/*
 * testlib_scratch.h: a scratch folder for tests that write files, from the
 * COG_SCRATCH environment variable set by CTest (or a fresh temporary one),
 * and the paths of the built executables (COG_BIN).
 */
#ifndef COG_TESTLIB_SCRATCH_H
#define COG_TESTLIB_SCRATCH_H

#include <stddef.h>

/* The scratch folder, created on first use (mkdir -p). Never NULL. */
const char *test_scratch_dir(void);
/* Writes scratch/name into out[n]; returns out. */
char *test_scratch_path(const char *name, char *out, size_t n);
/* Writes the text into scratch/name; returns the path (static buffer per call site not kept). */
void test_write_text(const char *path, const char *text);
/* Folder holding the executables (build/), from COG_BIN; "." if unset. */
const char *test_bin_dir(void);
/* Runs a shell command, returns its exit status (0..255, or -1). */
int test_run(const char *cmd);
/* Size of a file in bytes, or -1 if it does not exist. */
long long test_file_size(const char *path);

#endif
