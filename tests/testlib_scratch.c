/*
 * testlib_scratch.c: scratch folders and small file helpers for tests.
 */
#include "testlib_scratch.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

static char scratch[4096];

static void mkdir_p(char *path)
{
    for (char *p = path + 1; *p; p++) {
        if (*p == '/') {
            *p = 0;
            mkdir(path, 0777);
            *p = '/';
        }
    }
    mkdir(path, 0777);
}

const char *test_scratch_dir(void)
{
    if (scratch[0])
        return scratch;
    const char *env = getenv("COG_SCRATCH");
    if (env && *env) {
        snprintf(scratch, sizeof scratch, "%s", env);
        mkdir_p(scratch);
    } else {
        snprintf(scratch, sizeof scratch, "/tmp/cogmesh-test-XXXXXX");
        if (!mkdtemp(scratch)) {
            fprintf(stderr, "cannot create a scratch folder: %s\n", strerror(errno));
            abort();
        }
    }
    return scratch;
}

char *test_scratch_path(const char *name, char *out, size_t n)
{
    snprintf(out, n, "%s/%s", test_scratch_dir(), name);
    return out;
}

void test_write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f) {
        fprintf(stderr, "cannot write %s: %s\n", path, strerror(errno));
        abort();
    }
    fputs(text, f);
    fclose(f);
}

const char *test_bin_dir(void)
{
    const char *env = getenv("COG_BIN");
    return env && *env ? env : ".";
}

int test_run(const char *cmd)
{
    int r = system(cmd);
    if (r == -1 || !WIFEXITED(r))
        return -1;
    return WEXITSTATUS(r);
}

long long test_file_size(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0 ? (long long)sb.st_size : -1;
}
