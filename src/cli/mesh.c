/*
 * mesh.c: `cogmesh INPUT -o OUT.vtu [options]` and the batch form
 * `cogmesh -o OUTDIR/ INPUT... [--list FILE] [--jobs N] [--skip-existing]
 * [--shard K/N]`: read a label image, mesh it with the anisotropic octree
 * mesher, write the mesh; a report (one file) or a summary table (batch).
 * In a batch a bad file is reported and skipped while the rest convert;
 * the exit status is 0 only if every file converted.
 *
 * An input mesh (.vtu, .vtk, .msh: tetrahedra or planar triangles with a
 * label per cell) is the geometry itself (COG §2.6, the grid of the
 * previous time step): it is remeshed through its mesh geometry, its
 * interfaces giving the interface size, and --sample OLD.vtu:NAME carries
 * the point data NAME of a mesh over (barycentric in the cell that holds
 * each new vertex).
 */
#include "cli_private.h"
#include "plugins.h"
#include "util_private.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#define MAX_LIST 256
#define MAX_SAMPLE 16
#define SAMPLE_NAME_MAX 64

/* What --min-island changed in one input. */
typedef struct island_report {
    int64_t min;                /* --min-island N; 0 = not given */
    cog_island_stats s;
    int32_t nremoved;           /* labels gone, all of whose components were islands */
    int32_t removed[MAX_LIST];  /* the first MAX_LIST of them */
    double seconds;
} island_report;

typedef struct mesh_args {
    cli_input_options in;
    cog_mesh_options mesh;
    char **inputs;
    size_t ninput, input_cap;
    const char *output, *stats, *format, *list;
    int quiet;
    int jobs;
    int skip_existing;
    int shard_k, shard_n;       /* 1-based shard K of N; 0 = all */
    int distance_given;         /* --distance was on the command line */
    size_t budget;              /* bytes one conversion may use (cli_memory_budget), 0 = unknown */
    int32_t background[MAX_LIST];
    int32_t size_label[MAX_LIST];
    double size_value[MAX_LIST];
    int nsample;                /* --sample FILE[:NAME] */
    const char *sample_path[MAX_SAMPLE];
    char sample_path_buf[MAX_SAMPLE][4096];
    char sample_name[MAX_SAMPLE][SAMPLE_NAME_MAX];
    const char *size_field;     /* --size-field FILE */
    bool sample_named[MAX_SAMPLE]; /* NAME was given */
    const char *label_array;    /* --label-array NAME for input meshes, or NULL ("label") */
} mesh_args;

void cli_mesh_usage(FILE *f)
{
    fputs("usage: cogmesh INPUT -o OUT.vtu [options]\n"
          "       cogmesh -o OUTDIR/ INPUT... [--list FILE] [--jobs N] [--skip-existing] [--shard K/N]\n"
          "  --size H               maximal edge length (physical units; default 8 x the interface size)\n"
          "  --boundary-size H      interface edge length (default: the voxel spacing, per axis)\n"
          "  --distance D           refine interfaces only where the mesh would lie farther than D\n"
          "                         from them (3D default: half the smallest spacing; 0: every\n"
          "                         interface down to the interface size)\n"
          "  --label-size L=H,...   maximal edge length inside label L\n"
          "  --size-field FILE      a scalar image of desired maximal edge lengths (physical units,\n"
          "                         > 0; made from a distance map, an error estimate): the edge\n"
          "                         length at a point is at most the smallest of --size,\n"
          "                         --label-size and the field there (placed as --sample; no\n"
          "                         constraint beyond its box)\n"
          "  --isotropic            refine interfaces in every direction\n"
          "  --max-aspect R         largest edge-length ratio of an octree cell (3D default: 3)\n"
          "  --grading G            smoother size transitions: about G+1 layers per size (default 0)\n"
          "  --background L,...     labels not meshed (default 0)\n"
          "  --keep-background      mesh the background labels too\n"
          "  --min-island N         before meshing, every connected component of fewer than N\n"
          "                         voxels (pixels; face neighbours: 6 in 3D, 4 in 2D) takes the\n"
          "                         label it shares most faces with (ties: the smallest label);\n"
          "                         background labels too (e.g. --palette-nearest --min-island 20\n"
          "                         cleans the middle-colour specks of an anti-aliased profile)\n",
          f);
    fputs("  --no-optimize          the raw Delaunay mesh: no sliver removal (default: optimised\n"
          "                         for finite elements, angles kept away from 0 and 180 degrees)\n"
          "  --delaunay             finite volumes: exact Delaunay, every interface and boundary\n"
          "                         facet with an empty diametral sphere (no other optimisation)\n"
          "  --correction-budget N  boundary points the correction may add (default: the node count)\n"
          "  --max-memory SIZE      peak memory a conversion may use (e.g. 24G, 500M; a plain number\n"
          "                         is megabytes; default and at most: the memory available); an\n"
          "                         input or settings that would need more are refused at once\n"
          "  --sample FILE[:NAME]   a scalar image (CT intensities, porosity; any grey input format)\n"
          "                         sampled onto the mesh: point data (trilinear at each vertex) and\n"
          "                         cell data per region (only voxels of the cell's own label count),\n"
          "                         named NAME (default: the file's stem); may be repeated; placed by\n"
          "                         world coordinates, or voxel by voxel when either has no frame;\n"
          "                         written to vtu, vtk and msh (other formats are refused)\n"
          "                         a mesh FILE (.vtu, .vtk, .msh): its point data NAME (default: its\n"
          "                         only point array), barycentric in the cell holding each vertex\n",
          f);
    fputs("  --format F             output format, else from the extension of OUT (vtu)\n"
          "  --stats FILE.json      write counts, per-stage seconds, volumes and quality\n"
          "                         (batch: --stats DIR/ writes DIR/NAME.json per input)\n"
          "  -q                     no report, no progress (failures are still reported on stderr)\n"
          "batch: --list FILE       inputs, one per line (# comments)\n"
          "       --jobs N          convert N files at once\n"
          "       --skip-existing   keep outputs that exist (outputs are complete or absent)\n"
          "       --shard K/N       convert only inputs K, K+N, K+2N, ... (1 <= K <= N)\n",
          f);
    fputs("names and frames:\n"
          "  --label-names FILE     names of labels: an ITK-SNAP label description, a 3D Slicer\n"
          "                         colour table, a FreeSurfer LUT or a palette (over the input's\n"
          "                         own: 3D Slicer segment names, palette names)\n"
          "  --names L=NAME,...     names of labels, over every other (e.g. 1=liver,2=portal vein);\n"
          "                         outputs name groups after them: liver, liver|portal_vein, liver|box\n"
          "  --world ras|lps        move the mesh into this world frame (default: the input's own;\n"
          "                         NIfTI is RAS, MetaImage and 3D Slicer's NRRD LPS)\n"
          "  --flatten-layers       a 3D Slicer segmentation whose segments overlap: the later\n"
          "                         segment covers the earlier (default: refused)\n"
          "mesh inputs (.vtu, .vtk, .msh: tetrahedra, or triangles of a 2D mesh, a label per cell):\n"
          "  remeshed as they are (COG's grid of the previous time step); labels from the cell array\n"
          "  \"label\" (.vtu, .vtk) or the physical tags (.msh); outside the mesh the first\n"
          "  --background label (default 0); the interface size defaults to the mean edge length\n"
          "  of the input's interface facets\n"
          "  --label-array NAME     the integer cell array with the labels of a .vtu or .vtk input\n"
          "  input options: --spacing SX,SY,SZ --origin X,Y,Z --palette FILE --palette-nearest\n"
          "                 --threshold T --thresholds T1,T2,... --dims NX,NY,NZ --type T\n"
          "                 --big-endian --header-bytes N\n",
          f);
}

static void input_stem(const char *input, char *out, size_t n);

/* --sample FILE[:NAME]: NAME after the last ':' unless the whole argument
 * names an existing file; names keep letters, digits, '_', '-', '.', other
 * characters become '_'. */
static bool add_sample(mesh_args *a, const char *v)
{
    if (a->nsample >= MAX_SAMPLE) {
        cli_error("--sample: expected at most %d of them, found more", MAX_SAMPLE);
        return false;
    }
    int k = a->nsample;
    struct stat sb;
    const char *colon = strrchr(v, ':');
    char name[SAMPLE_NAME_MAX * 4] = "";
    if (colon && stat(v, &sb) != 0 && colon[1] && !strchr(colon + 1, '/')) {
        size_t n = (size_t)(colon - v);
        if (n == 0 || n >= sizeof a->sample_path_buf[k]) {
            cli_error("--sample: expected FILE:NAME, found \"%s\"", v);
            return false;
        }
        memcpy(a->sample_path_buf[k], v, n);
        a->sample_path_buf[k][n] = 0;
        snprintf(name, sizeof name, "%s", colon + 1);
        a->sample_named[k] = true;
    } else {
        snprintf(a->sample_path_buf[k], sizeof a->sample_path_buf[k], "%s", v);
        input_stem(v, name, sizeof name);
    }
    if (strlen(name) >= SAMPLE_NAME_MAX) {
        cli_error("--sample: expected a name of at most %d characters, found \"%s\"", SAMPLE_NAME_MAX - 1, name);
        return false;
    }
    for (char *c = name; *c; c++)
        if (!((*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || (*c >= '0' && *c <= '9') || *c == '_' ||
              *c == '-' || *c == '.'))
            *c = '_';
    if (!name[0])
        snprintf(name, sizeof name, "sample");
    for (int i = 0; i < k; i++)
        if (strcmp(a->sample_name[i], name) == 0) {
            cli_error("--sample: expected distinct names, found \"%s\" twice (give FILE:NAME)", name);
            return false;
        }
    snprintf(a->sample_name[k], sizeof a->sample_name[k], "%s", name);
    a->sample_path[k] = a->sample_path_buf[k];
    a->nsample++;
    return true;
}

static bool add_input(mesh_args *a, const char *s)
{
    if (a->ninput == a->input_cap) {
        size_t cap = a->input_cap ? 2 * a->input_cap : 16;
        char **p = realloc(a->inputs, cap * sizeof *p);
        if (!p) {
            cli_error("out of memory for the list of inputs");
            return false;
        }
        a->inputs = p;
        a->input_cap = cap;
    }
    a->inputs[a->ninput] = strdup(s);
    if (!a->inputs[a->ninput]) {
        cli_error("out of memory for the list of inputs");
        return false;
    }
    a->ninput++;
    return true;
}

static bool read_list(mesh_args *a, const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        cli_error("%s: cannot open the list of inputs: %s", path, strerror(errno));
        return false;
    }
    char line[4096];
    int lineno = 0;
    bool ok = true;
    while (ok && fgets(line, sizeof line, f)) {
        lineno++;
        size_t n = strlen(line);
        if (n == sizeof line - 1 && line[n - 1] != '\n') {
            cli_error("%s:%d: expected a path of at most %zu characters", path, lineno, sizeof line - 2);
            ok = false;
            break;
        }
        while (n && (line[n - 1] == '\n' || line[n - 1] == '\r' || line[n - 1] == ' ' || line[n - 1] == '\t'))
            line[--n] = 0;
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == 0 || *p == '#')
            continue;
        ok = add_input(a, p);
    }
    fclose(f);
    return ok;
}

static void free_args(mesh_args *a)
{
    cli_input_options_free(&a->in);
    for (size_t i = 0; i < a->ninput; i++)
        free(a->inputs[i]);
    free(a->inputs);
}

static bool parse_label_list(const char *opt, const char *s, int32_t *out, int32_t *n)
{
    *n = 0;
    const char *p = s;
    while (*p) {
        char *end;
        errno = 0;
        long v = strtol(p, &end, 10);
        if (end == p || errno || v < INT32_MIN || v > INT32_MAX || (*end && *end != ',') || *n == MAX_LIST) {
            cli_error("%s: expected labels separated by commas, found \"%s\"", opt, s);
            return false;
        }
        out[(*n)++] = (int32_t)v;
        p = *end ? end + 1 : end;
    }
    if (*n == 0) {
        cli_error("%s: expected labels separated by commas, found \"%s\"", opt, s);
        return false;
    }
    return true;
}

static bool parse_label_sizes(const char *opt, const char *s, mesh_args *a)
{
    const char *p = s;
    int32_t n = 0;
    while (*p) {
        char *end;
        errno = 0;
        long v = strtol(p, &end, 10);
        if (end == p || errno || v < INT32_MIN || v > INT32_MAX || *end != '=' || n == MAX_LIST)
            goto bad;
        p = end + 1;
        double h = strtod(p, &end);
        if (end == p || !(h > 0) || h > 1e300 || (*end && *end != ','))
            goto bad;
        a->size_label[n] = (int32_t)v;
        a->size_value[n] = h;
        n++;
        p = *end ? end + 1 : end;
    }
    if (n == 0)
        goto bad;
    a->mesh.nlabel_size = n;
    a->mesh.label_size_label = a->size_label;
    a->mesh.label_size = a->size_value;
    return true;
bad:
    cli_error("%s: expected LABEL=LENGTH pairs separated by commas (e.g. 1=2.5,3=0.8), found \"%s\"", opt, s);
    return false;
}

/* The folder of path (into dir, n bytes) and its last component. */
static const char *split_path(const char *path, char *dir, size_t n)
{
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(dir, n, ".");
    else
        snprintf(dir, n, "%.*s", slash == path ? 1 : (int)(slash - path), path);
    return slash ? slash + 1 : path;
}

/* Whether a and b name one file, also by other names (links, "./"); two
 * files not made yet are one where they have one name in one folder. */
static bool same_file(const char *a, const char *b)
{
    if (strcmp(a, b) == 0)
        return true;
    struct stat sa, sb;
    bool ea = stat(a, &sa) == 0, eb = stat(b, &sb) == 0;
    if (ea || eb)
        return ea && eb && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
    char da[4096], db[4096];
    const char *na = split_path(a, da, sizeof da), *nb = split_path(b, db, sizeof db);
    return *na && strcmp(na, nb) == 0 && stat(da, &sa) == 0 && stat(db, &sb) == 0 && sa.st_dev == sb.st_dev &&
           sa.st_ino == sb.st_ino;
}

static const char *const known_formats[] = {"vtu", "vtk", "msh", "msh4", "msh2", "mesh",
                                            "inp", "stl", "ply", "obj", "svg"};

static bool known_format(const char *f)
{
    for (size_t i = 0; i < sizeof known_formats / sizeof known_formats[0]; i++)
        if (strcasecmp(f, known_formats[i]) == 0)
            return true;
    return false;
}

static const char *value_of(int argc, char **argv, int *i)
{
    if (*i + 1 >= argc) {
        cli_error("%s: expected a value after it, found the end of the command line", argv[*i]);
        return NULL;
    }
    return argv[++*i];
}

static int parse(int argc, char **argv, mesh_args *a)
{
    for (int i = 0; i < argc; i++) {
        int r = cli_parse_input_option(&a->in, argc, argv, &i);
        if (r < 0)
            return COG_EXIT_USAGE;
        if (r > 0)
            continue;
        const char *o = argv[i], *v;
        double x[1];
        if (strcmp(o, "-o") == 0 || strcmp(o, "--output") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            a->output = v;
        } else if (strcmp(o, "--size") == 0) {
            if (!(v = value_of(argc, argv, &i)) || !cli_parse_doubles(o, v, 1, false, true, x))
                return COG_EXIT_USAGE;
            a->mesh.size = x[0];
        } else if (strcmp(o, "--boundary-size") == 0) {
            if (!(v = value_of(argc, argv, &i)) || !cli_parse_doubles(o, v, 1, false, true, x))
                return COG_EXIT_USAGE;
            a->mesh.boundary_size = x[0];
        } else if (strcmp(o, "--distance") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            char *end;
            errno = 0;
            double dd = strtod(v, &end);
            if (end == v || *end || errno == ERANGE || !isfinite(dd) || dd < 0) {
                cli_error("--distance: expected a distance of at least 0 in physical units (0: none, every "
                          "interface down to its interface size), found \"%s\"", v);
                return COG_EXIT_USAGE;
            }
            a->mesh.distance = dd;
            a->distance_given = 1;
        } else if (strcmp(o, "--max-aspect") == 0) {
            if (!(v = value_of(argc, argv, &i)) || !cli_parse_doubles(o, v, 1, false, true, x))
                return COG_EXIT_USAGE;
            if (x[0] < 1) {
                cli_error("--max-aspect: expected a ratio of at least 1, found \"%s\"", v);
                return COG_EXIT_USAGE;
            }
            a->mesh.max_aspect = x[0];
        } else if (strcmp(o, "--grading") == 0) {
            int32_t gr[1] = {0};
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            if (strcmp(v, "0") == 0)
                gr[0] = 0;
            else if (!cli_parse_ints(o, v, 1, gr) || gr[0] > 8) {
                if (gr[0] > 8)
                    cli_error("--grading: expected an integer from 0 to 8, found \"%s\"", v);
                return COG_EXIT_USAGE;
            }
            a->mesh.grading = gr[0];
        } else if (strcmp(o, "--label-size") == 0) {
            if (!(v = value_of(argc, argv, &i)) || !parse_label_sizes(o, v, a))
                return COG_EXIT_USAGE;
        } else if (strcmp(o, "--background") == 0) {
            if (!(v = value_of(argc, argv, &i)) || !parse_label_list(o, v, a->background, &a->mesh.nbackground))
                return COG_EXIT_USAGE;
            a->mesh.background = a->background;
        } else if (strcmp(o, "--correction-budget") == 0) {
            int32_t n[1];
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            if (strcmp(v, "0") == 0)
                a->mesh.correction_budget = -1;
            else if (!cli_parse_ints(o, v, 1, n))
                return COG_EXIT_USAGE;
            else
                a->mesh.correction_budget = n[0];
        } else if (strcmp(o, "--keep-background") == 0) {
            a->mesh.keep_background = 1;
        } else if (strcmp(o, "--isotropic") == 0) {
            a->mesh.isotropic = 1;
        } else if (strcmp(o, "--no-optimize") == 0) {
            a->mesh.optimize = 0;
        } else if (strcmp(o, "--delaunay") == 0) {
            a->mesh.delaunay = 1;
        } else if (strcmp(o, "--stats") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            a->stats = v;
        } else if (strcmp(o, "--sample") == 0) {
            if (!(v = value_of(argc, argv, &i)) || !add_sample(a, v))
                return COG_EXIT_USAGE;
        } else if (strcmp(o, "--size-field") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            if (a->size_field) {
                cli_error("--size-field: expected one size field, found a second one, \"%s\"", v);
                return COG_EXIT_USAGE;
            }
            a->size_field = v;
        } else if (strcmp(o, "--label-array") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            if (!v[0]) {
                cli_error("--label-array: expected the name of a cell array, found an empty name");
                return COG_EXIT_USAGE;
            }
            a->label_array = v;
        } else if (strcmp(o, "--format") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            a->format = v;
        } else if (strcmp(o, "--list") == 0) {
            if (!(v = value_of(argc, argv, &i)) || !read_list(a, v))
                return COG_EXIT_USAGE;
            a->list = v;
        } else if (strcmp(o, "--jobs") == 0 || strcmp(o, "-j") == 0) {
            int32_t n[1] = {0};
            if (!(v = value_of(argc, argv, &i)) || !cli_parse_ints(o, v, 1, n))
                return COG_EXIT_USAGE;
            if (n[0] > 256) {
                cli_error("%s: expected at most 256 jobs, found \"%s\"", o, v);
                return COG_EXIT_USAGE;
            }
            a->jobs = n[0];
        } else if (strcmp(o, "--skip-existing") == 0) {
            a->skip_existing = 1;
        } else if (strcmp(o, "--shard") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            char *end;
            errno = 0;
            long k = strtol(v, &end, 10), n = 0;
            if (end != v && *end == '/') {
                char *e2;
                n = strtol(end + 1, &e2, 10);
                if (*e2 || e2 == end + 1)
                    n = 0;
            }
            if (errno || k < 1 || n < 1 || k > n || n > 1000000) {
                cli_error("--shard: expected K/N with 1 <= K <= N (e.g. 3/16), found \"%s\"", v);
                return COG_EXIT_USAGE;
            }
            a->shard_k = (int)k;
            a->shard_n = (int)n;
        } else if (strcmp(o, "-q") == 0 || strcmp(o, "--quiet") == 0) {
            a->quiet = 1;
        } else if (strcmp(o, "-h") == 0 || strcmp(o, "--help") == 0) {
            cli_mesh_usage(stdout);
            exit(COG_EXIT_OK);
        } else if (o[0] == '-' && o[1]) {
            cli_error("unknown option \"%s\" (see cogmesh --help)", o);
            return COG_EXIT_USAGE;
        } else if (!add_input(a, o)) {
            return COG_EXIT_USAGE;
        }
    }
    if (a->distance_given && a->mesh.distance > 0 && a->mesh.delaunay) {
        cli_error("--distance: expected 0 with --delaunay (boundary conforming needs interfaces at the "
                  "interface size), found %g", a->mesh.distance);
        return COG_EXIT_USAGE;
    }
    if (a->ninput == 0) {
        cli_error("expected an input image, stack or folder, found none (see cogmesh --help)");
        return COG_EXIT_USAGE;
    }
    if (!a->output) {
        cli_error("expected an output mesh (-o OUT.vtu, or -o OUTDIR/ for several inputs), found none");
        return COG_EXIT_USAGE;
    }
    if (a->stats && same_file(a->stats, a->output)) {
        cli_error("%s: expected different files for --stats and -o, found the same", a->stats);
        return COG_EXIT_USAGE;
    }
    if (a->format && !known_format(a->format)) {
        cli_error("--format: expected vtu, vtk, msh (msh4), msh2, mesh, inp, stl, ply, obj or svg, found \"%s\"",
                  a->format);
        return COG_EXIT_USAGE;
    }
    size_t ol = strlen(a->output);
    bool dir_output = a->ninput > 1 || a->list || (ol && a->output[ol - 1] == '/');
    struct stat sb;
    dir_output |= stat(a->output, &sb) == 0 && S_ISDIR(sb.st_mode);
    if (!dir_output && same_file(a->inputs[0], a->output)) {
        cli_error("%s: expected an output other than the input, found the input itself", a->output);
        return COG_EXIT_USAGE;
    }
    if (!dir_output && a->stats && same_file(a->inputs[0], a->stats)) {
        cli_error("%s: expected a --stats file other than the input, found the input itself", a->stats);
        return COG_EXIT_USAGE;
    }
    if (!dir_output && !a->format && !cog_mesh_format_of_path(a->output)) {
        cli_error("%s: expected an output ending in .vtu, .vtk, .msh, .mesh, .inp, .stl, .ply, .obj or .svg "
                  "(or --format F), found another extension",
                  a->output);
        return COG_EXIT_USAGE;
    }
    if (a->nsample > 0) {
        /* Refused before anything is read: a geometry-only output would silently drop the data asked for. */
        const char *f = a->format ? a->format : dir_output ? "vtu" : cog_mesh_format_of_path(a->output);
        bool data = strcasecmp(f, "vtu") == 0 || strcasecmp(f, "vtk") == 0 || strncasecmp(f, "msh", 3) == 0;
        if (!data) {
            cli_error("--sample: expected an output that carries data (vtu, vtk, msh), found %s, which holds "
                      "geometry only", f);
            return COG_EXIT_USAGE;
        }
    }
    return COG_EXIT_OK;
}

static void print_islands(FILE *f, const island_report *ir, bool two_d)
{
    const char *unit = two_d ? "pixels" : "voxels";
    fprintf(f, "  islands: %lld of %lld components under %lld %s given the label they border most (%lld %s, "
               "%.3f s)",
            (long long)ir->s.islands, (long long)ir->s.components, (long long)ir->min, unit, (long long)ir->s.voxels,
            unit, ir->seconds);
    if (ir->nremoved > 0) {
        fprintf(f, "; label%s gone (every component under %lld):", ir->nremoved > 1 ? "s" : "", (long long)ir->min);
        for (int32_t i = 0; i < ir->nremoved && i < MAX_LIST; i++)
            fprintf(f, " %d", (int)ir->removed[i]);
        if (ir->nremoved > MAX_LIST)
            fprintf(f, " and %d more", (int)(ir->nremoved - MAX_LIST));
    }
    fputc('\n', f);
}

/* The smallest and largest value of a size field. */
static void field_range(const cog_scalar_grid *s, double *lo, double *hi)
{
    size_t n = (size_t)s->nx * (size_t)s->ny * (size_t)s->nz;
    *lo = INFINITY;
    *hi = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        *lo = fmin(*lo, s->value[i]);
        *hi = fmax(*hi, s->value[i]);
    }
}

/* A size field placed by world coordinates must overlap the labels' box
 * (the box of voxel centres); beyond its own box it sets no constraint,
 * so *covers says whether it spans the labels' box. */
static cog_status check_field_box(cog_context *ctx, const char *path, const char *input, const cog_labelgrid *g,
                                  const cog_scalar_grid *s, bool *covers)
{
    static const char axis[3] = {'x', 'y', 'z'};
    const int32_t gn[3] = {g->nx, g->ny, g->nz}, sn[3] = {s->nx, s->ny, s->nz};
    *covers = true;
    for (int d = 0; d < 3; d++) {
        if (gn[d] == 1 || sn[d] == 1)
            continue;
        double a0 = g->origin[d], a1 = a0 + (double)(gn[d] - 1) * g->spacing[d];
        double b0 = s->origin[d], b1 = b0 + (double)(sn[d] - 1) * s->spacing[d];
        if (b1 < a0 || b0 > a1)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a size field overlapping the labels of %s, found it "
                            "from %g to %g along %c, theirs from %g to %g", path, input, b0, b1, axis[d], a0, a1);
        *covers &= b0 <= a0 && b1 >= a1;
    }
    return COG_OK;
}

/* What a mesh was made from, for reports: a label image or a mesh. */
typedef struct source {
    const cog_labelgrid *g;             /* an image input, else NULL */
    const cog_mesh_geometry_info *mesh; /* a mesh input, else NULL */
    const cog_mesh_input *input;        /* the mesh input's arrays */
} source;

/* The volume (2D: area) of label in the input: voxels times the voxel's
 * volume, or the input mesh's cells. */
static double source_volume(const source *src, int dim, int32_t label)
{
    if (src->mesh) {
        int32_t i = cog_sorted_find(src->mesh->label_value, src->mesh->nlabel, label);
        return i < 0 ? 0 : src->mesh->label_volume[i];
    }
    const cog_labelgrid *g = src->g;
    double voxel = g->spacing[0] * g->spacing[1] * (dim == 3 ? g->spacing[2] : 1.0);
    cog_index li = cog_labelgrid_label_index(g, label);
    return li == COG_NONE ? 0 : (double)g->label_voxels[li] * voxel;
}

static void print_report(const char *input, const char *output, const source *src, const cog_mesh *m,
                         const cog_mesh_options *o, const cli_labels *l, const island_report *ir)
{
    const cog_mesh_stats *s = &m->stats;
    const char *cell = m->dim == 3 ? "tetrahedra" : "triangles";
    const char *facet = m->dim == 3 ? "boundary triangles" : "boundary segments";
    printf("%s -> %s\n", input, output);
    if (src->mesh)
        printf("  input mesh: %lld %s (%lld flat ones dropped), labels from the %s, %lld interface facets of mean "
               "edge %.4g\n", (long long)src->mesh->cells, src->mesh->dim == 3 ? "tetrahedra" : "triangles",
               (long long)src->mesh->flat_cells, src->input->label_source, (long long)src->mesh->interface_facets,
               src->mesh->interface_edge);
    printf("  %lld nodes, %d %s, %d %s, %d faces\n", (long long)m->nvertex, (int)m->ncell, cell,
           (int)m->nfacet, facet, (int)m->nface);
    if (s->distance > 0)
        printf("  approximation distance %.3g: interfaces refined only where the mesh would lie farther\n",
               s->distance);
    printf("  world frame %s (%s)\n", l->frame[0] ? l->frame : "none", l->frame_source);
    if (ir->min > 0)
        print_islands(stdout, ir, m->dim == 2);
    printf("  %12s %12s %16s %16s  %s\n", "label", m->dim == 3 ? "tetrahedra" : "triangles",
           m->dim == 3 ? "volume" : "area", src->mesh ? "input mesh" : "image (voxels)", l->names.n ? "name" : "");
    for (int32_t i = 0; i < m->nlabel; i++) {
        double img = source_volume(src, m->dim, m->label_value[i]);
        const char *name = cog_label_names_get(&l->names, m->label_value[i]);
        printf("  %12d %12lld %16.6g %16.6g  %s\n", (int)m->label_value[i], (long long)m->label_cells[i],
               m->label_volume[i], img, name ? name : "");
    }
    const char *angles = m->dim == 3 ? "dihedral" : "triangle";
    double cells = m->ncell > 0 ? (double)m->ncell : 1;
    printf("  quality: %s angles %.2f to %.2f degrees, radius-edge max %.3g mean %.3g, %lld slivers,\n"
           "           %.1f%% of circumcentres in their region\n",
           angles, s->min_angle, s->max_angle, s->max_radius_edge, s->mean_radius_edge, (long long)s->slivers,
           100 * s->circumcentre_inside);
    printf("  %s angles: %lld cells (%.2f%%) under 10 deg, %lld (%.2f%%) under 15, %lld (%.2f%%) under 20, "
           "%lld (%.2f%%) over 160\n",
           angles, (long long)s->angle_under[0], 100 * (double)s->angle_under[0] / cells,
           (long long)s->angle_under[1], 100 * (double)s->angle_under[1] / cells, (long long)s->angle_under[2],
           100 * (double)s->angle_under[2] / cells, (long long)s->angle_over160,
           100 * (double)s->angle_over160 / cells);
    printf("  Delaunay: %lld non-Delaunay facets between cells", (long long)s->non_delaunay);
    if (s->non_delaunay_rounding > 0)
        printf(" (%lld of them rounding-size: points cospherical in the lattice, rounded apart in the output "
               "coordinates)",
               (long long)s->non_delaunay_rounding);
    printf("\n  Gabriel: %lld of %lld %s (%.1f%%) with an empty diametral %s\n", (long long)s->gabriel_facets,
           (long long)s->boundary_facets, facet,
           s->boundary_facets ? 100 * (double)s->gabriel_facets / (double)s->boundary_facets : 100.0,
           m->dim == 3 ? "sphere" : "circle");
    if (!o->optimize && !o->delaunay)
        printf("  optimisation: off (the raw pipeline mesh)\n");
    else
        printf("  optimisation (%s): %lld flips, %lld smoothed, %lld slid, %lld inserted, %lld contracted, %lld "
               "cells left out of 15-165 deg; %s angles before %.2f to %.2f degrees; %.3f s\n",
               o->delaunay ? "finite volumes" : "finite elements", (long long)s->flips, (long long)s->smoothed,
               (long long)s->slid, (long long)s->opt_inserted, (long long)s->opt_collapsed, (long long)s->opt_left,
               angles, s->min_angle_raw,
               s->max_angle_raw, s->seconds_optimize);
    /* Smallest angle per cell, as a histogram. */
    int64_t most = 1;
    for (int b = 0; b < 9; b++)
        most = s->min_angle_histogram[b] > most ? s->min_angle_histogram[b] : most;
    printf("  smallest %s angle per cell:\n", m->dim == 3 ? "dihedral" : "triangle");
    for (int b = 0; b < 9; b++) {
        int bar = (int)(40.0 * (double)s->min_angle_histogram[b] / (double)most + 0.5);
        printf("    %2d-%2d deg %10lld %.*s\n", 10 * b, 10 * b + 10, (long long)s->min_angle_histogram[b], bar,
               "########################################");
    }
    printf("  boundary: %lld crossings, %lld nodes shifted, %lld points inserted, %lld corrected, %lld retagged\n",
           (long long)s->crossings, (long long)s->shifted, (long long)s->inserted, (long long)s->corrected,
           (long long)s->retagged);
    if (s->conform_inserted > 0 || s->conform_left > 0)
        printf("  conforming: %lld points added, %lld encroached facets left, %.3f s\n",
               (long long)s->conform_inserted, (long long)s->conform_left, s->seconds_conform);
    printf("  seconds: refine %.3f, shift %.3f, Delaunay %.3f, correct %.3f, tag %.3f, extract %.3f, "
           "quality %.3f, total %.3f\n",
           s->seconds_refine, s->seconds_shift, s->seconds_delaunay, s->seconds_correct, s->seconds_tag,
           s->seconds_extract, s->seconds_quality, s->seconds_total);
}

/* A number, or null where it is not finite (JSON has no infinity). */
static void json_number(FILE *f, bool general, double x)
{
    if (isfinite(x))
        fprintf(f, general ? "%.6g" : "%.6f", x);
    else
        fputs("null", f);
}

static cog_status write_stats(cog_context *ctx, const char *path, const char *input, const char *output,
                              const source *src, const cog_mesh *m, const cog_mesh_options *o, double read_s,
                              double write_s, const cli_labels *l, const island_report *ir,
                              const char *field_path, const mesh_args *a, const bool *mesh_sample,
                              const cog_sample_stats *ss)
{
    /* Composed in memory, then written like the mesh (cog_write_file): a
     * failed or killed run leaves the old file or the complete new one. */
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    if (!f)
        return cog_fail(ctx, COG_ERR_NOMEM, "cannot write %s: out of memory for the statistics", path);
    const cog_mesh_stats *s = &m->stats;
    fprintf(f, "{\n  \"input\": ");
    cli_json_string(f, input);
    fprintf(f, ",\n  \"output\": ");
    cli_json_string(f, output);
    fprintf(f, ",\n  \"dimension\": %d,\n", m->dim);
    const cog_labelgrid *g = src->g;
    if (g)
        fprintf(f, "  \"dims\": [%d, %d, %d],\n  \"spacing\": [%.17g, %.17g, %.17g],\n", (int)g->nx, (int)g->ny,
                (int)g->nz, g->spacing[0], g->spacing[1], g->spacing[2]);
    else
        fprintf(f, "  \"input_mesh\": {\"cells\": %lld, \"flat_cells\": %lld, \"interface_facets\": %lld, "
                "\"interface_edge\": %.17g, \"labels_from\": \"%s\"},\n", (long long)src->mesh->cells,
                (long long)src->mesh->flat_cells, (long long)src->mesh->interface_facets, src->mesh->interface_edge,
                src->input->label_source);
    fprintf(f, "  \"nodes\": %lld,\n  \"cells\": %lld,\n  \"facets\": %lld,\n  \"faces\": %d,\n",
            (long long)m->nvertex, (long long)m->ncell, (long long)m->nfacet, (int)m->nface);
    fprintf(f, "  \"distance\": %.17g,\n", s->distance);
    if (ir->min > 0) {
        fprintf(f, "  \"islands\": {\"min_island\": %lld, \"components\": %lld, \"relabelled\": %lld, "
                   "\"voxels\": %lld, \"labels_before\": %d, \"labels_after\": %d, \"labels_removed\": [",
                (long long)ir->min, (long long)ir->s.components, (long long)ir->s.islands, (long long)ir->s.voxels,
                (int)ir->s.labels_before, (int)ir->s.labels_after);
        for (int32_t i = 0; i < ir->nremoved && i < MAX_LIST; i++)
            fprintf(f, "%s%d", i ? ", " : "", (int)ir->removed[i]);
        fprintf(f, "], \"seconds\": %.6f},\n", ir->seconds);
    } else {
        fprintf(f, "  \"islands\": null,\n");
    }
    /* --sample: where each came from and how its values were found. */
    fprintf(f, "  \"samples\": [");
    for (int k = 0; k < a->nsample; k++) {
        fprintf(f, "%s\n    {\"name\": ", k ? "," : "");
        cli_json_string(f, a->sample_name[k]);
        fprintf(f, ", \"file\": ");
        cli_json_string(f, a->sample_path[k]);
        fprintf(f, ", \"from\": \"%s\", \"vertices_outside\": %lld", mesh_sample[k] ? "mesh" : "image",
                (long long)ss[k].vertices_outside);
        if (!mesh_sample[k])
            fprintf(f, ", \"cells_mean\": %lld, \"cells_corner\": %lld, \"cells_near\": %lld, \"cells_free\": %lld",
                    (long long)ss[k].cells_mean, (long long)ss[k].cells_corner, (long long)ss[k].cells_near,
                    (long long)ss[k].cells_free);
        fputc('}', f);
    }
    fprintf(f, "%s],\n", a->nsample ? "\n  " : "");
    fprintf(f, "  \"size_field\": ");
    if (o->size_field && field_path) {
        double lo, hi;
        field_range(o->size_field, &lo, &hi);
        fprintf(f, "{\"file\": ");
        cli_json_string(f, field_path);
        fprintf(f, ", \"min\": %.17g, \"max\": %.17g},\n", lo, hi);
    } else {
        fprintf(f, "null,\n");
    }
    cli_labels_json(f, l);
    fprintf(f, "  \"labels\": [");
    for (int32_t i = 0; i < m->nlabel; i++) {
        fprintf(f, "%s\n    {\"label\": %d, \"cells\": %lld, \"volume\": %.17g, \"%s\": %.17g, "
                "\"name\": ", i ? "," : "", (int)m->label_value[i], (long long)m->label_cells[i], m->label_volume[i],
                g ? "image_volume" : "input_volume", source_volume(src, m->dim, m->label_value[i]));
        const char *name = cog_label_names_get(&l->names, m->label_value[i]);
        if (name)
            cli_json_string(f, name);
        else
            fputs("null", f);
        fputc('}', f);
    }
    fprintf(f, "\n  ],\n  \"face_table\": [");
    for (int32_t i = 0; i < m->nface; i++)
        fprintf(f, "%s\n    {\"id\": %d, \"labels\": [%d, %d]}", i ? "," : "", (int)i, (int)m->face_label[2 * i],
                (int)m->face_label[2 * i + 1]);
    /* The plugins this process has loaded so far (plugins.h): none for a
     * TIFF stack meshed to a format of our own. */
    fprintf(f, "\n  ],\n  \"plugins\": [");
    for (int p = 0, n = 0; p < COG_PLUGIN_COUNT; p++)
        if (cog_plugin_loaded((cog_plugin_id)p))
            fprintf(f, "%s\"%s\"", n++ ? ", " : "", cog_plugin_name((cog_plugin_id)p));
    fprintf(f, "],\n  \"seconds\": {\"read\": %.6f, \"refine\": %.6f, \"shift\": %.6f, \"delaunay\": %.6f, "
               "\"correct\": %.6f, \"tag\": %.6f, \"extract\": %.6f, \"quality\": %.6f, \"mesh_total\": %.6f, "
               "\"write\": %.6f},\n",
            read_s, s->seconds_refine, s->seconds_shift, s->seconds_delaunay, s->seconds_correct, s->seconds_tag,
            s->seconds_extract, s->seconds_quality, s->seconds_total, write_s);
    fprintf(f, "  \"counters\": {\"octree_cells\": %lld, \"lattice_and_boundary_nodes\": %lld, \"crossings\": %lld, "
               "\"shifted\": %lld, \"inserted\": %lld, \"line_points\": %lld, \"vertex_points\": %lld, "
               "\"corrected\": %lld, \"correction_left\": %lld, \"retagged\": %lld, \"region_calls\": %lld, "
               "\"face_calls\": %lld, \"merged\": %lld, \"physical_delaunay\": %d},\n",
            (long long)s->octree_cells, (long long)s->nodes, (long long)s->crossings, (long long)s->shifted,
            (long long)s->inserted, (long long)s->line_points, (long long)s->vertex_points, (long long)s->corrected,
            (long long)s->correction_left, (long long)s->retagged, (long long)s->region_calls,
            (long long)s->face_calls, (long long)s->merged, (int)s->physical_delaunay);
    fprintf(f, "  \"estimate\": {\"nodes\": %.0f, \"bytes\": %.0f},\n", s->estimated_nodes, s->estimated_bytes);
    fprintf(f, "  \"conform\": {\"inserted\": %lld, \"left\": %lld, \"seconds\": %.6f},\n",
            (long long)s->conform_inserted, (long long)s->conform_left, s->seconds_conform);
    fprintf(f, "  \"quality\": {\"non_delaunay_facets\": %lld, \"min_angle\": %.6f, \"max_angle\": %.6f, "
               "\"max_radius_edge\": ",
            (long long)s->non_delaunay, s->min_angle, s->max_angle);
    json_number(f, true, s->max_radius_edge);
    fprintf(f, ", \"mean_radius_edge\": %.6f, \"slivers\": %lld, \"circumcentre_inside\": %.6f, "
               "\"min_angle_histogram\": [",
            s->mean_radius_edge, (long long)s->slivers, s->circumcentre_inside);
    for (int b = 0; b < 18; b++)
        fprintf(f, "%s%lld", b ? ", " : "", (long long)s->min_angle_histogram[b]);
    fprintf(f, "],\n              \"angles\": \"%s\", \"angle_under_10\": %lld, \"angle_under_15\": %lld, "
               "\"angle_under_20\": %lld, \"angle_over_160\": %lld,\n"
               "              \"non_delaunay_rounding\": %lld, \"boundary_facets\": %lld, \"gabriel_facets\": %lld},\n",
            m->dim == 3 ? "dihedral" : "triangle", (long long)s->angle_under[0], (long long)s->angle_under[1],
            (long long)s->angle_under[2], (long long)s->angle_over160, (long long)s->non_delaunay_rounding,
            (long long)s->boundary_facets, (long long)s->gabriel_facets);
    /* The optimiser's counters; the angles before it only where it ran. */
    bool ran = o->optimize || o->delaunay;
    fprintf(f, "  \"optimize\": {\"mode\": \"%s\", \"flips\": %lld, \"smoothed\": %lld, \"slid\": %lld, "
               "\"opt_inserted\": %lld, \"opt_collapsed\": %lld, \"opt_hair\": %lld, \"opt_left\": %lld, "
               "\"min_angle_raw\": ",
            o->delaunay ? "delaunay" : o->optimize ? "fem" : "off", (long long)s->flips, (long long)s->smoothed,
            (long long)s->slid, (long long)s->opt_inserted, (long long)s->opt_collapsed, (long long)s->opt_hair,
            (long long)s->opt_left);
    json_number(f, false, ran ? s->min_angle_raw : NAN);
    fprintf(f, ", \"max_angle_raw\": ");
    json_number(f, false, ran ? s->max_angle_raw : NAN);
    fprintf(f, ", \"seconds_optimize\": %.6f}\n}\n", s->seconds_optimize);
    cog_status st = (ferror(f) | (fclose(f) != 0))
                        ? cog_fail(ctx, COG_ERR_NOMEM, "cannot write %s: out of memory for the statistics", path)
                        : cog_write_file(ctx, path, text, len);
    free(text);
    return st;
}

/* ---- progress ------------------------------------------------------------ */

typedef struct progress_state {
    const char *stage;
    int last;
} progress_state;

static void show_progress(void *user, const char *stage, double fraction)
{
    progress_state *p = user;
    int pct = (int)(100 * fraction);
    if (p->stage && strcmp(p->stage, stage) == 0 && pct == p->last)
        return;
    if (p->stage && strcmp(p->stage, stage) != 0)
        fputc('\n', stderr);
    p->stage = stage;
    p->last = pct;
    int bar = pct / 4;
    fprintf(stderr, "\r  %-9s [%-25.*s] %3d%%", stage, bar, "#########################", pct);
    if (fraction >= 1)
        p->stage = NULL, fputc('\n', stderr);
    fflush(stderr);
}

/* ---- one conversion -------------------------------------------------------- */

typedef struct job_result {
    int state; /* 0 converted, 1 failed, 2 skipped (output exists) */
    char message[COG_MESSAGE_SIZE];
    cog_index nodes, cells;
    double seconds;
} job_result;

/* The format an output gets, or NULL (unknown). */
static const char *output_format(const mesh_args *a, const char *output)
{
    return a->format ? a->format : cog_mesh_format_of_path(output);
}

/* Formats that cannot hold a mesh of this dimension, found before meshing. */
static cog_status check_dimension(cog_context *ctx, const char *output, const char *format, int dim)
{
    bool surface = strcasecmp(format, "stl") == 0 || strcasecmp(format, "ply") == 0 || strcasecmp(format, "obj") == 0;
    if (dim == 3 && strcasecmp(format, "svg") == 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: expected a 2D input for an SVG picture, found a 3D volume", output);
    if (dim == 2 && surface)
        return cog_fail(ctx, COG_ERR_ARG, "%s: expected a 3D input for %s interface surfaces, found a 2D image",
                        output, format);
    return COG_OK;
}

static cog_status write_output(cog_context *ctx, const char *path, const cog_mesh *m, const char *format,
                               const cog_palette *pal, const cli_labels *l, const cog_mesh_field *fields,
                               int nfield)
{
    cog_mesh_write_options wo = {.palette = pal,
                                 .names = l->names.n ? &l->names : NULL,
                                 .frame = l->frame,
                                 .frame_source = l->frame_source,
                                 .nfield = nfield,
                                 .field = fields};
    return cog_write_mesh_opt(ctx, path, m, format, &wo);
}

static bool ends_with_raw(const char *path)
{
    size_t n = strlen(path);
    return n >= 4 && strcasecmp(path + n - 4, ".raw") == 0;
}

/* Reads the scalar image at path (--sample, --size-field) and puts it into
 * the coordinates of the label grid g: by world coordinates when both
 * carry a frame (converted between anatomical frames), voxel by voxel
 * (dimensions must match) when either has none or --spacing/--origin
 * moved the labels. With lengths, every value must be greater than 0 (a
 * size field), checked in the file's own voxel order. */
static cog_status read_sample(cog_context *ctx, const mesh_args *a, const char *path, bool lengths, const char *input,
                              const cog_labelgrid *g, const cli_labels *l, cog_scalar_grid *s)
{
    cog_read_options ro;
    cog_read_options_init(&ro);
    ro.threads = a->in.read.threads;
    if (ends_with_raw(path)) {
        /* A raw image has no header: it takes the labels' raw layout. */
        memcpy(ro.raw_dims, a->in.read.raw_dims, sizeof ro.raw_dims);
        ro.raw_type = a->in.read.raw_type;
        ro.raw_big_endian = a->in.read.raw_big_endian;
        ro.raw_header = a->in.read.raw_header;
    }
    cog_image_meta sm;
    cog_status st = cog_read_values(ctx, path, &ro, s, &sm);
    size_t nv = st == COG_OK ? (size_t)s->nx * (size_t)s->ny * (size_t)s->nz : 0;
    for (size_t i = 0; lengths && i < nv && st == COG_OK; i++)
        if (!(s->value[i] > 0))
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected edge lengths greater than 0 in a size field, found %g at "
                          "voxel (%zu, %zu, %zu)", path, s->value[i], i % (size_t)s->nx,
                          i / (size_t)s->nx % (size_t)s->ny, i / ((size_t)s->nx * (size_t)s->ny));
    const char *lf = l->meta.frame, *sf = sm.frame;
    bool moved = a->in.read.have_spacing || a->in.read.have_origin;
    if (st == COG_OK && (g->nz == 1) != (s->nz == 1))
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a %s scalar image like the labels of %s, found %d x %d x %d "
                      "voxels", path, g->nz == 1 ? "2D" : "3D", input, (int)s->nx, (int)s->ny, (int)s->nz);
    else if (st == COG_OK && (!lf[0] || !sf[0] || moved)) {
        if (s->nx != g->nx || s->ny != g->ny || s->nz != g->nz)
            st = cog_fail(ctx, COG_ERR_FORMAT,
                          "%s: expected %d x %d x %d voxels like the labels of %s (an image is placed voxel by "
                          "voxel when %s), found %d x %d x %d", path, (int)g->nx, (int)g->ny, (int)g->nz, input,
                          moved ? "--spacing or --origin moves the labels"
                          : !sf[0] ? sm.frame_source : l->meta.frame_source,
                          (int)s->nx, (int)s->ny, (int)s->nz);
        else {
            memcpy(s->spacing, g->spacing, sizeof s->spacing);
            memcpy(s->origin, g->origin, sizeof s->origin);
        }
    } else if (st == COG_OK && strcmp(lf, sf) != 0) {
        int sign[3];
        if (cog_frame_signs(lf, sign) && cog_frame_signs(sf, sign))
            st = cog_scalar_grid_convert_frame(ctx, s, sf, lf);
        else
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a scalar image in the world frame of %s, %s (%s), found "
                          "%s (%s), which cannot be converted", path, input, lf, l->meta.frame_source, sf,
                          sm.frame_source);
    }
    cog_image_meta_free(&sm);
    if (st != COG_OK)
        cog_scalar_grid_free(s);
    return st;
}

/* --min-island: the islands of g relabelled, the labels that went with them listed. */
static cog_status remove_islands(cog_context *ctx, const char *input, cog_labelgrid *g, island_report *ir)
{
    double t0 = cli_now();
    int32_t n = g->nlabel;
    int32_t *before = malloc((size_t)(n > 0 ? n : 1) * sizeof *before);
    if (!before)
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: out of memory for the labels before --min-island", input);
    memcpy(before, g->label_value, (size_t)n * sizeof *before);
    cog_status st = cog_labelgrid_remove_islands(ctx, g, ir->min, COG_CONNECT_FACE, &ir->s);
    /* Both lists are sorted; the grid's is a subset of the old one. */
    for (int32_t i = 0, j = 0; st == COG_OK && i < n; i++) {
        if (j < g->nlabel && g->label_value[j] == before[i]) {
            j++;
            continue;
        }
        if (ir->nremoved < MAX_LIST)
            ir->removed[ir->nremoved] = before[i];
        ir->nremoved++;
    }
    free(before);
    ir->seconds = cli_now() - t0;
    return st;
}

/* A mesh input's labels: the names of --label-names and --names; no world
 * frame (--world is refused). */
static cog_status mesh_input_labels(cog_context *ctx, const char *input, const cli_input_options *in,
                                    cli_labels *l)
{
    memset(l, 0, sizeof *l);
    snprintf(l->frame_source, sizeof l->frame_source, "an input mesh carries no world frame");
    if (in->world)
        return cog_fail(ctx, COG_ERR_ARG, "%s: expected an input with a world frame for --world %s, found a mesh, "
                        "which carries none", input, in->world);
    const char *image_only = cli_image_only_option(in);
    if (image_only)
        return cog_fail(ctx, COG_ERR_ARG, "%s: expected a label image for %s, found a mesh, whose regions are its "
                        "cells' labels", input, image_only);
    return cog_label_names_merge(ctx, &l->names, &in->given);
}

/* Reads an input mesh and makes its mesh geometry; outside it the first
 * background label. */
static cog_status read_mesh_input(cog_context *ctx, const mesh_args *a, const char *input, cog_mesh_input *mi,
                                  cog_geometry **geo)
{
    cog_status st = cog_read_mesh(ctx, input, a->label_array, mi);
    int32_t outside = a->mesh.nbackground > 0 ? a->mesh.background[0] : 0;
    if (st == COG_OK)
        st = cog_mesh_geometry_create(ctx, mi->dim, mi->npoint, mi->xyz, mi->ncell, mi->cells, mi->label, outside,
                                      geo);
    if (st != COG_OK && !strstr(ctx->message, input)) {
        char msg[COG_MESSAGE_SIZE];
        snprintf(msg, sizeof msg, "%.300s: %.700s", input, ctx->message);
        memcpy(ctx->message, msg, sizeof msg);
    }
    return st;
}

/* A mesh sample: the point array NAME of the mesh in a->sample_path[k]
 * (without NAME its only one) at each vertex of m, barycentric in the cell
 * of the sample mesh that holds it; *outside counts the vertices no cell
 * holds (valued from the nearest cell). */
static cog_status sample_mesh(cog_context *ctx, const mesh_args *a, int k, int dim, const cog_mesh *m,
                              double *point, int64_t *outside)
{
    const char *path = a->sample_path[k];
    cog_mesh_input si;
    cog_geometry *sg = NULL;
    *outside = 0;
    cog_status st = cog_read_mesh(ctx, path, a->label_array, &si);
    int f = -1;
    if (st == COG_OK && si.dim != dim)
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a %dD sample mesh like the input, found a %dD one", path, dim,
                      (int)si.dim);
    for (int i = 0; st == COG_OK && i < si.nfield; i++)
        if (a->sample_named[k] ? strcmp(si.field[i].name, a->sample_name[k]) == 0 : si.nfield == 1)
            f = i;
    if (st == COG_OK && f < 0) {
        char list[512] = "";
        size_t n = 0;
        for (int i = 0; i < si.nfield && n < sizeof list; i++) {
            int w = snprintf(list + n, sizeof list - n, "%s\"%s\"", i ? ", " : "", si.field[i].name);
            n += w > 0 ? (size_t)w : 0;
        }
        if (a->sample_named[k])
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected point data \"%s\" of one value a point, found %s", path,
                          a->sample_name[k], si.nfield ? list : "none");
        else
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected one point array (or --sample %s:NAME), found %s", path,
                          path, si.nfield ? list : "none");
    }
    if (st == COG_OK)
        st = cog_mesh_geometry_create(ctx, si.dim, si.npoint, si.xyz, si.ncell, si.cells, si.label, INT32_MIN, &sg);
    cog_index hint = COG_NONE;
    for (cog_index v = 0; st == COG_OK && v < m->nvertex; v++) {
        cog_index vert[4];
        double w[4];
        int inside;
        hint = cog_mesh_geometry_locate(sg, m->xyz + 3 * (size_t)v, hint, vert, w, &inside);
        double x = 0;
        for (int c = 0; c <= dim; c++)
            x += w[c] * si.field[f].value[vert[c]];
        point[v] = x;
        *outside += !inside;
    }
    cog_geometry_free(sg);
    cog_mesh_input_free(&si);
    return st;
}

/* Reads, meshes, writes input to output (and stats). With report, the
 * report goes to stdout and progress to a terminal. */
static void convert_one(const mesh_args *a, const char *input, const char *output, const char *stats,
                        bool report, job_result *r)
{
    memset(r, 0, sizeof *r);
    double t0 = cli_now();
    cog_context ctx;
    cog_context_init(&ctx);
    ctx.memory_limit = a->in.memory_limit;
    /* What this conversion may use at its peak: the reader refuses an
     * input that cannot fit before reading it, the mesher settings that
     * cannot fit before refining. */
    size_t budget = a->budget;
    ctx.memory_budget = budget;
    if (same_file(input, output) || (stats && same_file(input, stats))) {
        bool out = same_file(input, output);
        r->state = 1;
        snprintf(r->message, sizeof r->message, "%s: expected %s other than the input, found the input itself",
                 out ? output : stats, out ? "an output" : "a --stats file");
        return;
    }
    cog_labelgrid *g = NULL;
    cog_geometry *geo = NULL;
    cog_mesh *m = NULL;
    cog_mesh_input mi;
    memset(&mi, 0, sizeof mi);
    bool mesh_in = cog_is_mesh_path(input);
    cog_mesh_options mo = a->mesh;
    progress_state ps = {NULL, -1};
    if (report && !a->quiet && isatty(STDERR_FILENO)) {
        mo.progress = show_progress;
        mo.progress_user = &ps;
    }
    /* A plugin the output needs is loaded first: when it is missing the
     * run stops before the input is read and meshed. */
    const char *format = output_format(a, output);
    cog_status st = cog_write_mesh_prepare(&ctx, output, format);
    double t_read = cli_now();
    cli_labels lab;
    memset(&lab, 0, sizeof lab);
    if (st == COG_OK && mesh_in) {
        st = mesh_input_labels(&ctx, input, &a->in, &lab);
        if (st == COG_OK)
            st = read_mesh_input(&ctx, a, input, &mi, &geo);
    } else if (st == COG_OK) {
        st = cli_labels_read(&ctx, input, &a->in, &g, &lab);
    }
    double read_s = cli_now() - t_read;
    /* Notes (names of absent labels, layers combined) also in a batch, one line each. */
    if (st == COG_OK && !a->quiet && !mesh_in)
        cli_labels_notes(input, &lab);
    int dim = mesh_in ? mi.dim : g ? (g->nz == 1 ? 2 : 3) : 3;
    if (st == COG_OK)
        st = check_dimension(&ctx, output, format, dim);
    /* After the palette or thresholds made labels of the input, before anything is meshed. */
    island_report ir;
    memset(&ir, 0, sizeof ir);
    ir.min = a->in.min_island;
    if (st == COG_OK && ir.min > 0 && !mesh_in)
        st = remove_islands(&ctx, input, g, &ir);
    cog_scalar_grid samples[MAX_SAMPLE];
    memset(samples, 0, sizeof samples);
    bool mesh_sample[MAX_SAMPLE];
    for (int k = 0; k < a->nsample && st == COG_OK; k++) {
        mesh_sample[k] = cog_is_mesh_path(a->sample_path[k]);
        if (mesh_sample[k])
            continue;
        if (mesh_in)
            st = cog_fail(&ctx, COG_ERR_ARG, "%s: expected a mesh (.vtu, .vtk, .msh) to sample onto the remeshed %s, "
                          "found a scalar image, which a mesh input cannot place", a->sample_path[k], input);
        else
            st = read_sample(&ctx, a, a->sample_path[k], false, input, g, &lab, &samples[k]);
    }
    cog_palette pal = {0};
    if (st == COG_OK && a->in.read.palette_path && strcasecmp(format, "svg") == 0)
        st = cog_palette_read(&ctx, a->in.read.palette_path, &pal);
    if (st == COG_OK && !mesh_in && (g->nx < 2 || g->ny < 2))
        st = cog_fail(&ctx, COG_ERR_FORMAT, "%s: expected at least 2 voxels along x and y, found %d x %d", input,
                      (int)g->nx, (int)g->ny);
    if (st == COG_OK && !mesh_in)
        st = cog_voxel_geometry_create(&ctx, g, &geo);
    const cog_mesh_geometry_info *info = mesh_in && geo ? cog_mesh_geometry_get_info(geo) : NULL;
    if (st == COG_OK && budget) {
        size_t held = mesh_in ? 0 : cog_labelgrid_bytes(g) + cog_voxel_geometry_bytes(geo);
        ctx.memory_budget = budget > held ? budget - held : 1;
    }
    /* The size field is read against what the labels leave of the budget
     * (its reader refuses a file that cannot fit before reading it); its
     * values are held through the meshing, and the mesher counts its
     * summary in its own estimate. */
    cog_scalar_grid field;
    memset(&field, 0, sizeof field);
    bool field_covers = true;
    if (st == COG_OK && a->size_field && mesh_in)
        st = cog_fail(&ctx, COG_ERR_ARG, "%s: expected a label image to place the size field %s on, found a mesh, "
                      "which has no voxel grid", input, a->size_field);
    else if (st == COG_OK && a->size_field)
        st = read_sample(&ctx, a, a->size_field, true, input, g, &lab, &field);
    if (st == COG_OK && a->size_field)
        st = check_field_box(&ctx, a->size_field, input, g, &field, &field_covers);
    if (st == COG_OK && a->size_field) {
        size_t held = (size_t)field.nx * (size_t)field.ny * (size_t)field.nz * sizeof(double);
        if (ctx.memory_budget)
            ctx.memory_budget = ctx.memory_budget > held ? ctx.memory_budget - held : 1;
        mo.size_field = &field;
    }
    if (st == COG_OK) {
        /* The interface size: the voxel spacing, or the input mesh's own
         * interface edge length. */
        double h = info ? info->interface_edge : 0;
        for (int d = 0; d < 3; d++)
            mo.boundary_axis[d] = info ? h : g->spacing[d];
        /* The default approximation distance: half a voxel (half an
         * interface edge of an input mesh), for 3D inputs that are not
         * made boundary conforming. */
        double hmin = info ? h : fmin(g->spacing[0], fmin(g->spacing[1], g->spacing[2]));
        if (!a->distance_given && dim == 3 && !mo.delaunay)
            mo.distance = COG_DISTANCE_AUTO * hmin;
        mo.face_table = g;
        st = cog_mesh_generate(&ctx, geo, &mo, &m);
        if (st == COG_PARTIAL && !a->quiet)
            cli_error("%s: %s", input, ctx.message);
    }
    /* Sampled in the coordinates of the input, before any change of frame. */
    cog_mesh_field fields[MAX_SAMPLE];
    cog_sample_stats sstats[MAX_SAMPLE];
    memset(sstats, 0, sizeof sstats);
    double *fbuf[MAX_SAMPLE];
    memset(fbuf, 0, sizeof fbuf);
    for (int k = 0; k < a->nsample && (st == COG_OK || st == COG_PARTIAL); k++) {
        cog_status was = st;
        fbuf[k] = cog_alloc_array(&ctx, (size_t)m->nvertex + (size_t)m->ncell, sizeof(double), false, "sampled values",
                                  &st);
        if (!fbuf[k])
            break;
        if (mesh_sample[k]) {
            fields[k] = (cog_mesh_field){a->sample_name[k], fbuf[k], NULL};
            st = sample_mesh(&ctx, a, k, dim, m, fbuf[k], &sstats[k].vertices_outside);
        } else {
            fields[k] = (cog_mesh_field){a->sample_name[k], fbuf[k], fbuf[k] + m->nvertex};
            st = cog_mesh_sample(&ctx, m, g, &samples[k], fbuf[k], fbuf[k] + m->nvertex, &sstats[k]);
        }
        if (st == COG_OK)
            st = was;
    }
    if (st == COG_OK || st == COG_PARTIAL)
        st = cli_labels_convert(&ctx, &lab, m);
    source src = {g, info, &mi};
    if (st == COG_OK || st == COG_PARTIAL) {
        double t1 = cli_now();
        st = write_output(&ctx, output, m, format, pal.n ? &pal : NULL, &lab, fields, a->nsample);
        double write_s = cli_now() - t1;
        if (st == COG_OK && stats &&
            (st = write_stats(&ctx, stats, input, output, &src, m, &mo, read_s, write_s, &lab, &ir, a->size_field, a,
                              mesh_sample, sstats)) != COG_OK)
            remove(output);
    }
    if (st != COG_OK) {
        r->state = 1;
        if (!strstr(ctx.message, input) && !strstr(ctx.message, output))
            snprintf(r->message, sizeof r->message, "%.300s: %.700s", input, ctx.message);
        else
            memcpy(r->message, ctx.message, sizeof r->message);
    } else {
        r->nodes = m->nvertex;
        r->cells = m->ncell;
        if (report && !a->quiet) {
            print_report(input, output, &src, m, &mo, &lab, &ir);
            if (a->size_field) {
                double lo, hi;
                field_range(&field, &lo, &hi);
                printf("  size field %s: edge lengths %.4g to %.4g%s\n", a->size_field, lo, hi,
                       field_covers ? "" : ", over part of the labels' box only (no constraint beyond it)");
            }
            for (int k = 0; k < a->nsample; k++) {
                const cog_sample_stats *ss = &sstats[k];
                printf("  sample %s (%s): point data at %lld vertices", a->sample_name[k], a->sample_path[k],
                       (long long)m->nvertex);
                if (ss->vertices_outside > 0)
                    printf(" (%lld outside the %s: %s values)", (long long)ss->vertices_outside,
                           mesh_sample[k] ? "sample mesh" : "image", mesh_sample[k] ? "nearest-cell" : "border");
                if (mesh_sample[k])
                    printf(", barycentric in the sample mesh's cells\n");
                else
                    printf("; cell data per region: %lld cells from their own voxels, %lld from same-label corners, "
                           "%lld from nearby same-label voxels, %lld unrestricted\n", (long long)ss->cells_mean,
                           (long long)ss->cells_corner, (long long)ss->cells_near, (long long)ss->cells_free);
            }
        }
    }
    for (int k = 0; k < MAX_SAMPLE; k++) {
        free(fbuf[k]);
        cog_scalar_grid_free(&samples[k]);
    }
    cog_scalar_grid_free(&field);
    r->seconds = cli_now() - t0;
    cli_labels_free(&lab);
    cog_palette_free(&pal);
    cog_mesh_free(m);
    cog_geometry_free(geo);
    cog_mesh_input_free(&mi);
    cog_labelgrid_free(g);
}

/* ---- batch ----------------------------------------------------------------- */

static bool is_dir_path(const char *p)
{
    size_t n = strlen(p);
    struct stat sb;
    return (n && p[n - 1] == '/') || (stat(p, &sb) == 0 && S_ISDIR(sb.st_mode));
}

/* NAME of an input: its last path component without the image extension
 * (".nii.gz" as one); for a pattern, the folder it lies in. */
static void input_stem(const char *input, char *out, size_t n)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", input);
    size_t len = strlen(buf);
    while (len > 1 && buf[len - 1] == '/')
        buf[--len] = 0;
    if (strpbrk(buf, "*?[")) {
        char *slash = strrchr(buf, '/');
        if (slash)
            *slash = 0;
        else
            snprintf(buf, sizeof buf, "slices");
    }
    const char *base = strrchr(buf, '/');
    base = base ? base + 1 : buf;
    snprintf(out, n, "%s", base);
    char *dot = strrchr(out, '.');
    if (dot && dot != out && strcasecmp(dot, ".gz") == 0) {
        *dot = 0;
        dot = strrchr(out, '.');
    }
    if (dot && dot != out)
        *dot = 0;
}

static const char *format_extension(const char *format)
{
    if (!format)
        return "vtu";
    if (strcasecmp(format, "msh2") == 0 || strcasecmp(format, "msh4") == 0)
        return "msh";
    return format;
}

typedef struct batch {
    const mesh_args *a;
    char **outputs, **stats;
    size_t *todo;
    size_t ntodo, next, done;
    job_result *results;
    pthread_mutex_t lock;
    bool tty;
} batch;

static void *worker(void *arg)
{
    batch *b = arg;
    for (;;) {
        pthread_mutex_lock(&b->lock);
        size_t k = b->next < b->ntodo ? b->next++ : b->ntodo;
        pthread_mutex_unlock(&b->lock);
        if (k >= b->ntodo)
            return NULL;
        size_t i = b->todo[k];
        convert_one(b->a, b->a->inputs[i], b->outputs[i], b->stats ? b->stats[i] : NULL, false, &b->results[i]);
        pthread_mutex_lock(&b->lock);
        b->done++;
        /* -q silences the progress lines, never a failure. */
        const job_result *r = &b->results[i];
        if (r->state != 0 && b->a->quiet)
            cli_error("%s", r->message);
        else if (r->state != 0)
            fprintf(stderr, "[%zu/%zu] failed: %s\n", b->done, b->ntodo, r->message);
        else if (!b->a->quiet)
            fprintf(stderr, "[%zu/%zu] %s -> %s: %d cells, %.2f s\n", b->done, b->ntodo, b->a->inputs[i],
                    b->outputs[i], (int)r->cells, r->seconds);
        pthread_mutex_unlock(&b->lock);
    }
}

/* A file by device and inode, for finding a batch output that is an input
 * under another name. */
typedef struct file_key {
    dev_t dev;
    ino_t ino;
    size_t input;
} file_key;

static int file_key_cmp(const void *x, const void *y)
{
    const file_key *p = x, *q = y;
    if (p->dev != q->dev)
        return p->dev < q->dev ? -1 : 1;
    if (p->ino != q->ino)
        return p->ino < q->ino ? -1 : 1;
    return 0;
}

/* Refuses a batch in which an output or a statistics file would replace an
 * input (inputs[j] written by the job of inputs[i]). Returns false after
 * printing the sentence. */
static bool outputs_spare_inputs(const mesh_args *a, char *const *outputs, char *const *stats, bool *nomem)
{
    size_t n = a->ninput, nkey = 0;
    file_key *keys = calloc(n ? n : 1, sizeof *keys);
    *nomem = !keys;
    if (!keys)
        return false;
    struct stat sb;
    for (size_t i = 0; i < n; i++)
        if (stat(a->inputs[i], &sb) == 0 && !S_ISDIR(sb.st_mode))
            keys[nkey++] = (file_key){sb.st_dev, sb.st_ino, i};
    qsort(keys, nkey, sizeof *keys, file_key_cmp);
    bool spared = true;
    for (size_t i = 0; i < n && spared; i++)
        for (int k = 0; k < 2 && spared; k++) {
            const char *path = k == 0 ? outputs[i] : stats ? stats[i] : NULL;
            if (!path || stat(path, &sb) != 0)
                continue;
            file_key want = {sb.st_dev, sb.st_ino, 0};
            const file_key *hit = bsearch(&want, keys, nkey, sizeof *keys, file_key_cmp);
            if (hit) {
                cli_error("%s: expected %s of %s that is not an input, found the input %s", path,
                          k == 0 ? "the output" : "the statistics file", a->inputs[i], a->inputs[hit->input]);
                spared = false;
            }
        }
    free(keys);
    return spared;
}

static int run_batch(const mesh_args *a)
{
    size_t n = a->ninput;
    const char *dir = a->output;
    size_t dl = strlen(dir);
    while (dl > 1 && dir[dl - 1] == '/')
        dl--;
    char dirbuf[4096];
    snprintf(dirbuf, sizeof dirbuf, "%.*s", (int)dl, dir);
    struct stat sb;
    const char *sdir = NULL;
    char sdirbuf[4096];
    if (a->stats) {
        if (!is_dir_path(a->stats)) {
            cli_error("%s: expected a folder for --stats with several inputs (end it with /), found a file name",
                      a->stats);
            return COG_EXIT_USAGE;
        }
        size_t sl = strlen(a->stats);
        while (sl > 1 && a->stats[sl - 1] == '/')
            sl--;
        snprintf(sdirbuf, sizeof sdirbuf, "%.*s", (int)sl, a->stats);
        sdir = sdirbuf;
    }
    batch b = {.a = a};
    b.outputs = calloc(n, sizeof *b.outputs);
    b.stats = sdir ? calloc(n, sizeof *b.stats) : NULL;
    b.todo = calloc(n, sizeof *b.todo);
    b.results = calloc(n, sizeof *b.results);
    int code = COG_EXIT_OK;
    if (!b.outputs || !b.todo || !b.results || (sdir && !b.stats)) {
        cli_error("out of memory for the batch of %zu inputs", n);
        code = COG_EXIT_FAILED;
        goto out;
    }
    for (size_t i = 0; i < n; i++) {
        char stem[1024], path[8192 + 2048];
        input_stem(a->inputs[i], stem, sizeof stem);
        snprintf(path, sizeof path, "%s/%s.%s", dirbuf, stem, format_extension(a->format));
        b.outputs[i] = strdup(path);
        if (sdir) {
            snprintf(path, sizeof path, "%s/%s.json", sdir, stem);
            b.stats[i] = strdup(path);
        }
        if (!b.outputs[i] || (sdir && !b.stats[i])) {
            cli_error("out of memory for the batch of %zu inputs", n);
            code = COG_EXIT_FAILED;
            goto out;
        }
        for (size_t j = 0; j < i; j++)
            if (strcmp(b.outputs[j], b.outputs[i]) == 0) {
                cli_error("%s and %s: expected inputs with distinct names, found both writing %s", a->inputs[j],
                          a->inputs[i], b.outputs[i]);
                code = COG_EXIT_USAGE;
                goto out;
            }
    }
    bool nomem = false;
    if (!outputs_spare_inputs(a, b.outputs, b.stats, &nomem)) {
        if (nomem)
            cli_error("out of memory for the batch of %zu inputs", n);
        code = nomem ? COG_EXIT_FAILED : COG_EXIT_USAGE;
        goto out;
    }
    /* The folders (one level each), once the command line is known good. */
    if (stat(dirbuf, &sb) != 0 && mkdir(dirbuf, 0777) != 0) {
        cli_error("%s: cannot create the output folder: %s", dirbuf, strerror(errno));
        code = COG_EXIT_FAILED;
        goto out;
    }
    if (sdir && stat(sdir, &sb) != 0 && mkdir(sdir, 0777) != 0) {
        cli_error("%s: cannot create the statistics folder: %s", sdir, strerror(errno));
        code = COG_EXIT_FAILED;
        goto out;
    }
    size_t skipped = 0;
    for (size_t i = 0; i < n; i++) {
        if (a->shard_n && (int)(i % (size_t)a->shard_n) != a->shard_k - 1) {
            b.results[i].state = 3; /* another shard's */
            continue;
        }
        if (a->skip_existing && stat(b.outputs[i], &sb) == 0) {
            b.results[i].state = 2;
            skipped++;
            continue;
        }
        b.todo[b.ntodo++] = i;
    }
    pthread_mutex_init(&b.lock, NULL);
    int jobs = a->jobs > 0 ? a->jobs : 1;
    if ((size_t)jobs > b.ntodo)
        jobs = b.ntodo ? (int)b.ntodo : 1;
    pthread_t tid[256];
    int started = 0;
    for (int t = 1; t < jobs; t++) {
        if (pthread_create(&tid[t], NULL, worker, &b) != 0)
            break;
        started = t;
    }
    worker(&b);
    for (int t = 1; t <= started; t++)
        pthread_join(tid[t], NULL);
    pthread_mutex_destroy(&b.lock);

    /* Summary. */
    size_t ok = 0, failed = 0;
    if (!a->quiet)
        printf("%-9s %10s %10s %9s  %s\n", "status", "nodes", "cells", "seconds", "input -> output");
    for (size_t i = 0; i < n; i++) {
        const job_result *r = &b.results[i];
        if (r->state == 3)
            continue;
        ok += r->state == 0;
        failed += r->state == 1;
        if (a->quiet)
            continue;
        if (r->state == 0)
            printf("%-9s %10d %10d %9.2f  %s -> %s\n", "ok", (int)r->nodes, (int)r->cells, r->seconds,
                   a->inputs[i], b.outputs[i]);
        else if (r->state == 2)
            printf("%-9s %10s %10s %9s  %s -> %s (exists)\n", "skipped", "-", "-", "-", a->inputs[i], b.outputs[i]);
        else
            printf("%-9s %10s %10s %9.2f  %s\n", "FAILED", "-", "-", r->seconds, r->message);
    }
    if (!a->quiet)
        printf("%zu converted, %zu skipped, %zu failed\n", ok, skipped, failed);
    else if (failed)
        cli_error("%zu of %zu inputs failed (%zu converted, %zu skipped)", failed, ok + skipped + failed, ok,
                  skipped);
    if (failed)
        code = COG_EXIT_FAILED;
out:
    for (size_t i = 0; i < n; i++) {
        if (b.outputs)
            free(b.outputs[i]);
        if (b.stats)
            free(b.stats[i]);
    }
    free(b.outputs);
    free(b.stats);
    free(b.todo);
    free(b.results);
    return code;
}

int cli_mesh(int argc, char **argv)
{
    mesh_args a;
    memset(&a, 0, sizeof a);
    cli_input_options_init(&a.in);
    cog_mesh_options_init(&a.mesh);
    int r = parse(argc, argv, &a);
    if (r == COG_EXIT_OK)
        r = cli_input_options_load(&a.in);
    if (r != COG_EXIT_OK) {
        free_args(&a);
        return r;
    }
    bool batch_mode = a.ninput > 1 || a.list || is_dir_path(a.output);
    /* Measured once, before any job allocates: the jobs of a batch share it. */
    a.budget = cli_memory_budget(&a.in, batch_mode && a.jobs > 1 ? a.jobs : 1);
    if (batch_mode) {
        r = run_batch(&a);
        free_args(&a);
        return r;
    }
    if (a.skip_existing) {
        struct stat sb;
        if (stat(a.output, &sb) == 0) {
            if (!a.quiet)
                printf("%s exists: skipped\n", a.output);
            free_args(&a);
            return COG_EXIT_OK;
        }
    }
    job_result res;
    convert_one(&a, a.inputs[0], a.output, a.stats, true, &res);
    if (res.state == 1)
        cli_error("%s", res.message);
    free_args(&a);
    return res.state == 1 ? COG_EXIT_FAILED : COG_EXIT_OK;
}
