/*
 * args.c: strict parsing of the command line's numbers and of the options
 * shared by every command that reads an input. A bad value is one sentence
 * naming the option, what was expected and what was found.
 */
#include "cli_private.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

void cli_error(const char *fmt, ...)
{
    /* One write per line, so that the lines of batch workers never mix. */
    char line[2048];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    if (n >= 0 && (size_t)n < sizeof line) {
        fprintf(stderr, "cogmesh: %s\n", line);
        return;
    }
    va_start(ap, fmt);
    fputs("cogmesh: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

void cli_json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

double cli_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* "24G", "500M", "1.5T", "800K" (powers of 1024; a trailing B or iB is
 * allowed) or a plain number of megabytes, as Slurm's --mem takes it. */
static bool parse_memory(const char *opt, const char *s, size_t *out)
{
    char *end;
    errno = 0;
    double x = strtod(s, &end);
    double unit = 1048576.0;
    if (end != s && *end) {
        char u = (char)(*end >= 'a' && *end <= 'z' ? *end - 32 : *end);
        unit = u == 'K' ? 1024.0 : u == 'M' ? 1048576.0 : u == 'G' ? 1073741824.0 : u == 'T' ? 1099511627776.0 : 0;
        if (unit > 0) {
            end++;
            if (*end == 'i' && end[1] == 'B')
                end += 2;
            else if (*end == 'B' || *end == 'b')
                end++;
        }
    }
    double bytes = x * unit;
    if (end == s || *end || errno == ERANGE || !(unit > 0) || !isfinite(x) || !(x > 0) ||
        !(bytes < 1.8e19) || bytes < 1) {
        cli_error("%s: expected a memory size such as 24G, 500M or 2048 (megabytes), found \"%s\"", opt, s);
        return false;
    }
    *out = (size_t)bytes;
    return true;
}

/* A number from the first line of a file, or 0 ("max", absent). */
static unsigned long long read_number(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    unsigned long long v = 0;
    if (fscanf(f, "%llu", &v) != 1)
        v = 0;
    fclose(f);
    return v;
}

static size_t available_memory(void)
{
    unsigned long long avail = 0;
    FILE *f = fopen("/proc/meminfo", "r");
    if (f) {
        char line[256];
        while (fgets(line, sizeof line, f))
            if (sscanf(line, "MemAvailable: %llu kB", &avail) == 1) {
                avail *= 1024;
                break;
            }
        fclose(f);
    }
    /* A batch system's cgroup (v2, then v1) may allow less than the machine has. */
    static const char *const limit[2] = {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"};
    static const char *const usage[2] = {"/sys/fs/cgroup/memory.current",
                                         "/sys/fs/cgroup/memory/memory.usage_in_bytes"};
    for (int v = 0; v < 2; v++) {
        unsigned long long lim = read_number(limit[v]), used = read_number(usage[v]);
        if (lim > 0 && lim < (1ULL << 60)) {
            unsigned long long left = lim > used ? lim - used : 0;
            if (!avail || left < avail)
                avail = left;
            break;
        }
    }
    return avail > SIZE_MAX ? SIZE_MAX : (size_t)avail;
}

size_t cli_memory_budget(const cli_input_options *o, int jobs)
{
    size_t avail = available_memory(), budget = o->max_memory;
    if (avail && (!budget || avail < budget))
        budget = avail;
    if (jobs > 1)
        budget /= (size_t)jobs;
    return budget;
}

void cli_input_options_init(cli_input_options *o)
{
    memset(o, 0, sizeof *o);
    cog_read_options_init(&o->read);
}

void cli_input_options_free(cli_input_options *o)
{
    cog_label_names_free(&o->given);
}

int cli_input_options_load(cli_input_options *o)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_label_names_free(&o->given);
    if (o->label_names_path && cog_label_names_read(&ctx, o->label_names_path, &o->given) != COG_OK) {
        cli_error("%s", ctx.message);
        return COG_EXIT_FAILED;
    }
    if (o->names_list) {
        cog_label_names list = {0};
        cog_status st = cog_label_names_parse(&ctx, o->names_list, &list);
        if (st == COG_OK)
            st = cog_label_names_merge(&ctx, &o->given, &list);
        cog_label_names_free(&list);
        if (st != COG_OK) {
            cli_error("%s", ctx.message);
            return st == COG_ERR_ARG ? COG_EXIT_USAGE : COG_EXIT_FAILED;
        }
    }
    return COG_EXIT_OK;
}

bool cli_parse_doubles(const char *opt, const char *s, int n, bool allow_one, bool positive, double *v)
{
    const char *p = s;
    int k = 0;
    while (k < n) {
        char *end;
        errno = 0;
        double x = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(x) || (positive && !(x > 0)))
            break;
        v[k++] = x;
        p = end;
        if (*p == ',' && k < n) {
            p++;
            continue;
        }
        break;
    }
    if (*p == 0 && k == 1 && allow_one) {
        for (int i = 1; i < n; i++)
            v[i] = v[0];
        return true;
    }
    if (*p == 0 && k == n)
        return true;
    cli_error("%s: expected %d %s%s separated by commas%s, found \"%s\"", opt, n,
              positive ? "positive finite " : "finite ", n == 1 ? "number" : "numbers",
              allow_one ? " (or one for all)" : "", s);
    return false;
}

bool cli_parse_ints(const char *opt, const char *s, int n, int32_t *v)
{
    const char *p = s;
    int k = 0;
    while (k < n) {
        char *end;
        errno = 0;
        long x = strtol(p, &end, 10);
        if (end == p || errno || x <= 0 || x > INT32_MAX)
            break;
        v[k++] = (int32_t)x;
        p = end;
        if (*p == ',' && k < n) {
            p++;
            continue;
        }
        break;
    }
    if (*p == 0 && k == n)
        return true;
    cli_error("%s: expected %d positive integers separated by commas, found \"%s\"", opt, n, s);
    return false;
}

bool cli_parse_min_island(const char *s, int64_t *out)
{
    char *end;
    errno = 0;
    long long x = strtoll(s, &end, 10);
    /* Digits only: no sign, no blanks, no fraction. */
    if (s[0] < '0' || s[0] > '9' || end == s || *end || errno || x < 1) {
        cli_error("--min-island: expected a whole number of voxels of at least 1, found \"%s\"", s);
        return false;
    }
    *out = (int64_t)x;
    return true;
}

/* "--threshold T" or "--thresholds T1,T2,...": finite, strictly ascending. */
static bool parse_thresholds(const char *opt, const char *s, bool many, cog_read_options *r)
{
    if (r->nthreshold > 0) {
        cli_error("%s: give one of --threshold T and --thresholds T1,T2,..., once", opt);
        return false;
    }
    int max = many ? COG_READ_MAX_THRESHOLDS : 1;
    const char *p = s;
    int k = 0;
    for (;;) {
        char *end;
        errno = 0;
        double x = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(x) || k == max || (*end != ',' && *end != 0)) {
            if (many)
                cli_error("%s: expected up to %d finite numbers separated by commas, found \"%s\"", opt,
                          COG_READ_MAX_THRESHOLDS, s);
            else
                cli_error("%s: expected one finite number, found \"%s\"", opt, s);
            return false;
        }
        if (k > 0 && !(x > r->threshold[k - 1])) {
            cli_error("%s: expected strictly ascending values, found %g after %g", opt, x, r->threshold[k - 1]);
            return false;
        }
        r->threshold[k++] = x;
        if (*end == 0)
            break;
        p = end + 1;
    }
    r->nthreshold = k;
    return true;
}

static const char *value_of(int argc, char **argv, int *i)
{
    if (*i + 1 >= argc) {
        cli_error("%s: expected a value after it, found the end of the command line", argv[*i]);
        return NULL;
    }
    return argv[++*i];
}

int cli_parse_input_option(cli_input_options *o, int argc, char **argv, int *i)
{
    const char *a = argv[*i];
    const char *v;
    cog_read_options *r = &o->read;
    if (strcmp(a, "--spacing") == 0) {
        if (!(v = value_of(argc, argv, i)) || !cli_parse_doubles(a, v, 3, true, true, r->spacing))
            return -1;
        r->have_spacing = 1;
    } else if (strcmp(a, "--origin") == 0) {
        if (!(v = value_of(argc, argv, i)) || !cli_parse_doubles(a, v, 3, false, false, r->origin))
            return -1;
        r->have_origin = 1;
    } else if (strcmp(a, "--palette") == 0) {
        if (!(v = value_of(argc, argv, i)))
            return -1;
        r->palette_path = v;
    } else if (strcmp(a, "--palette-nearest") == 0) {
        r->palette_nearest = 1;
    } else if (strcmp(a, "--dims") == 0) {
        if (!(v = value_of(argc, argv, i)) || !cli_parse_ints(a, v, 3, r->raw_dims))
            return -1;
    } else if (strcmp(a, "--type") == 0) {
        if (!(v = value_of(argc, argv, i)))
            return -1;
        if (cog_sample_type_parse(v, &r->raw_type) != 0) {
            cli_error("--type: expected uint8, int8, uint16, int16, uint32 or int32, found \"%s\"", v);
            return -1;
        }
    } else if (strcmp(a, "--big-endian") == 0) {
        r->raw_big_endian = 1;
    } else if (strcmp(a, "--header-bytes") == 0) {
        int32_t h[1];
        if (!(v = value_of(argc, argv, i)))
            return -1;
        if (strcmp(v, "0") == 0)
            h[0] = 0;
        else if (!cli_parse_ints(a, v, 1, h))
            return -1;
        r->raw_header = (size_t)h[0];
    } else if (strcmp(a, "--threads") == 0) {
        int32_t t[1];
        if (!(v = value_of(argc, argv, i)) || !cli_parse_ints(a, v, 1, t))
            return -1;
        r->threads = t[0];
    } else if (strcmp(a, "--threshold") == 0 || strcmp(a, "--thresholds") == 0) {
        if (!(v = value_of(argc, argv, i)) || !parse_thresholds(a, v, a[11] == 's', r))
            return -1;
    } else if (strcmp(a, "--label-names") == 0) {
        if (!(v = value_of(argc, argv, i)))
            return -1;
        o->label_names_path = v;
    } else if (strcmp(a, "--names") == 0) {
        if (!(v = value_of(argc, argv, i)))
            return -1;
        o->names_list = v;
    } else if (strcmp(a, "--world") == 0) {
        if (!(v = value_of(argc, argv, i)))
            return -1;
        if (strcasecmp(v, "ras") == 0)
            o->world = "RAS";
        else if (strcasecmp(v, "lps") == 0)
            o->world = "LPS";
        else {
            cli_error("--world: expected ras or lps, found \"%s\"", v);
            return -1;
        }
    } else if (strcmp(a, "--min-island") == 0) {
        if (!(v = value_of(argc, argv, i)) || !cli_parse_min_island(v, &o->min_island))
            return -1;
    } else if (strcmp(a, "--flatten-layers") == 0) {
        r->flatten_layers = 1;
    } else if (strcmp(a, "--max-memory") == 0) {
        if (!(v = value_of(argc, argv, i)) || !parse_memory(a, v, &o->max_memory))
            return -1;
    } else if (strcmp(a, "--memory-limit") == 0) {
        double mb[1];
        if (!(v = value_of(argc, argv, i)) || !cli_parse_doubles(a, v, 1, false, true, mb))
            return -1;
        o->memory_limit = (size_t)(mb[0] * 1048576.0);
    } else {
        return 0;
    }
    return 1;
}

const char *cli_image_only_option(const cli_input_options *o)
{
    const cog_read_options *r = &o->read;
    if (r->have_spacing)
        return "--spacing";
    if (r->have_origin)
        return "--origin";
    if (r->palette_path)
        return "--palette";
    if (r->palette_nearest)
        return "--palette-nearest";
    if (r->nthreshold > 0)
        return r->nthreshold == 1 ? "--threshold" : "--thresholds";
    if (r->raw_dims[0] > 0 || r->raw_dims[1] > 0 || r->raw_dims[2] > 0)
        return "--dims";
    if (r->flatten_layers)
        return "--flatten-layers";
    if (o->min_island > 0)
        return "--min-island";
    return NULL;
}
