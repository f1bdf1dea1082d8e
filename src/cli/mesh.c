/*
 * mesh.c: `cogmesh INPUT -o OUT.vtu [options]`: reads a label image, meshes
 * it with the anisotropic octree mesher and writes the mesh, a report on
 * the terminal and optionally the statistics as JSON.
 */
#include "cli_private.h"
#include "util_private.h"

#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#define MAX_LIST 256

typedef struct mesh_args {
    cli_input_options in;
    cog_mesh_options mesh;
    const char *input, *output, *stats;
    int quiet;
    int32_t background[MAX_LIST];
    int32_t size_label[MAX_LIST];
    double size_value[MAX_LIST];
} mesh_args;

void cli_mesh_usage(FILE *f)
{
    fputs("usage: cogmesh INPUT -o OUT.vtu [options]\n"
          "  --size H               maximal edge length (physical units; default 8 x the interface size)\n"
          "  --boundary-size H      interface edge length (default: the voxel spacing, per axis)\n"
          "  --label-size L=H,...   maximal edge length inside label L\n"
          "  --isotropic            refine interfaces in every direction\n"
          "  --max-aspect R         largest edge-length ratio of an octree cell\n"
          "  --grading G            smoother size transitions: about G+1 layers per size (default 0)\n"
          "  --background L,...     labels not meshed (default 0)\n"
          "  --keep-background      mesh the background labels too\n"
          "  --correction-budget N  boundary points the correction may add (default: the node count)\n"
          "  --stats FILE.json      write counts, per-stage seconds, volumes and quality\n"
          "  -q                     no report\n"
          "  input options: --spacing SX,SY,SZ --origin X,Y,Z --palette FILE --palette-nearest\n"
          "                 --dims NX,NY,NZ --type T --big-endian --header-bytes N\n",
          f);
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
        } else if (strcmp(o, "--stats") == 0) {
            if (!(v = value_of(argc, argv, &i)))
                return COG_EXIT_USAGE;
            a->stats = v;
        } else if (strcmp(o, "-q") == 0 || strcmp(o, "--quiet") == 0) {
            a->quiet = 1;
        } else if (strcmp(o, "-h") == 0 || strcmp(o, "--help") == 0) {
            cli_mesh_usage(stdout);
            exit(COG_EXIT_OK);
        } else if (o[0] == '-' && o[1]) {
            cli_error("unknown option \"%s\" (see cogmesh --help)", o);
            return COG_EXIT_USAGE;
        } else if (a->input) {
            cli_error("expected one input, found a second one, \"%s\"", o);
            return COG_EXIT_USAGE;
        } else {
            a->input = o;
        }
    }
    if (!a->input) {
        cli_error("expected an input image, stack or folder, found none (see cogmesh --help)");
        return COG_EXIT_USAGE;
    }
    if (!a->output) {
        cli_error("expected an output mesh (-o OUT.vtu), found none");
        return COG_EXIT_USAGE;
    }
    const char *dot = strrchr(a->output, '.');
    if (!dot || strcasecmp(dot, ".vtu") != 0) {
        cli_error("%s: expected an output ending in .vtu, found another extension", a->output);
        return COG_EXIT_USAGE;
    }
    if (a->stats && strcmp(a->stats, a->output) == 0) {
        cli_error("%s: expected different files for --stats and -o, found the same", a->stats);
        return COG_EXIT_USAGE;
    }
    return COG_EXIT_OK;
}

/* Refuses an output that is the input (or the same file by another name). */
static bool same_file(const char *a, const char *b)
{
    if (strcmp(a, b) == 0)
        return true;
    struct stat sa, sb;
    return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

static void print_report(const mesh_args *a, const cog_labelgrid *g, const cog_mesh *m)
{
    const cog_mesh_stats *s = &m->stats;
    const char *cell = m->dim == 3 ? "tetrahedra" : "triangles";
    const char *facet = m->dim == 3 ? "boundary triangles" : "boundary segments";
    double voxel = g->spacing[0] * g->spacing[1] * (m->dim == 3 ? g->spacing[2] : 1.0);
    printf("%s -> %s\n", a->input, a->output);
    printf("  %lld nodes, %d %s, %d %s, %d faces\n", (long long)m->nvertex, (int)m->ncell, cell,
           (int)m->nfacet, facet, (int)m->nface);
    printf("  %12s %12s %16s %16s\n", "label", m->dim == 3 ? "tetrahedra" : "triangles",
           m->dim == 3 ? "volume" : "area", "image (voxels)");
    for (int32_t i = 0; i < m->nlabel; i++) {
        cog_index li = cog_labelgrid_label_index(g, m->label_value[i]);
        double img = li == COG_NONE ? 0 : (double)g->label_voxels[li] * voxel;
        printf("  %12d %12lld %16.6g %16.6g\n", (int)m->label_value[i], (long long)m->label_cells[i],
               m->label_volume[i], img);
    }
    printf("  quality: %s angles %.2f to %.2f degrees, radius-edge max %.3g mean %.3g, %lld slivers,\n"
           "           %.1f%% of circumcentres in their region, %lld non-Delaunay facets\n",
           m->dim == 3 ? "dihedral" : "triangle", s->min_angle, s->max_angle, s->max_radius_edge,
           s->mean_radius_edge, (long long)s->slivers, 100 * s->circumcentre_inside, (long long)s->non_delaunay);
    printf("  smallest angle per cell:");
    for (int b = 0; b < 9; b++)
        printf(" %d-%d:%lld", 10 * b, 10 * b + 10, (long long)s->min_angle_histogram[b]);
    printf("\n  boundary: %lld crossings, %lld nodes shifted, %lld points inserted, %lld corrected\n",
           (long long)s->crossings, (long long)s->shifted, (long long)s->inserted, (long long)s->corrected);
    printf("  seconds: refine %.3f, shift %.3f, Delaunay %.3f, correct %.3f, tag %.3f, extract %.3f, "
           "quality %.3f, total %.3f\n",
           s->seconds_refine, s->seconds_shift, s->seconds_delaunay, s->seconds_correct, s->seconds_tag,
           s->seconds_extract, s->seconds_quality, s->seconds_total);
}

static cog_status write_stats(cog_context *ctx, const char *path, const mesh_args *a, const cog_labelgrid *g,
                              const cog_mesh *m, double read_s, double write_s)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.partXXXXXX", path);
    int fd = mkstemp(tmp);
    if (fd < 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot create the statistics file: %s", path, strerror(errno));
    FILE *f = fdopen(fd, "w");
    if (!f) {
        close(fd);
        remove(tmp);
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot write the statistics file: %s", path, strerror(errno));
    }
    const cog_mesh_stats *s = &m->stats;
    fprintf(f, "{\n  \"input\": \"%s\",\n  \"output\": \"%s\",\n  \"dimension\": %d,\n", a->input, a->output, m->dim);
    fprintf(f, "  \"dims\": [%d, %d, %d],\n  \"spacing\": [%.17g, %.17g, %.17g],\n", (int)g->nx, (int)g->ny,
            (int)g->nz, g->spacing[0], g->spacing[1], g->spacing[2]);
    fprintf(f, "  \"nodes\": %lld,\n  \"cells\": %lld,\n  \"facets\": %lld,\n  \"faces\": %d,\n",
            (long long)m->nvertex, (long long)m->ncell, (long long)m->nfacet, (int)m->nface);
    fprintf(f, "  \"labels\": [");
    double voxel = g->spacing[0] * g->spacing[1] * (m->dim == 3 ? g->spacing[2] : 1.0);
    for (int32_t i = 0; i < m->nlabel; i++) {
        cog_index li = cog_labelgrid_label_index(g, m->label_value[i]);
        fprintf(f, "%s\n    {\"label\": %d, \"cells\": %lld, \"volume\": %.17g, \"image_volume\": %.17g}",
                i ? "," : "", (int)m->label_value[i], (long long)m->label_cells[i], m->label_volume[i],
                li == COG_NONE ? 0.0 : (double)g->label_voxels[li] * voxel);
    }
    fprintf(f, "\n  ],\n  \"face_table\": [");
    for (int32_t i = 0; i < m->nface; i++)
        fprintf(f, "%s\n    {\"id\": %d, \"labels\": [%d, %d]}", i ? "," : "", (int)i, (int)m->face_label[2 * i],
                (int)m->face_label[2 * i + 1]);
    fprintf(f, "\n  ],\n  \"seconds\": {\"read\": %.6f, \"refine\": %.6f, \"shift\": %.6f, \"delaunay\": %.6f, "
               "\"correct\": %.6f, \"tag\": %.6f, \"extract\": %.6f, \"quality\": %.6f, \"mesh_total\": %.6f, "
               "\"write\": %.6f},\n",
            read_s, s->seconds_refine, s->seconds_shift, s->seconds_delaunay, s->seconds_correct, s->seconds_tag,
            s->seconds_extract, s->seconds_quality, s->seconds_total, write_s);
    fprintf(f, "  \"counters\": {\"octree_cells\": %lld, \"lattice_and_boundary_nodes\": %lld, \"crossings\": %lld, "
               "\"shifted\": %lld, \"inserted\": %lld, \"line_points\": %lld, \"vertex_points\": %lld, "
               "\"corrected\": %lld, \"correction_left\": %lld, \"region_calls\": %lld, \"face_calls\": %lld},\n",
            (long long)s->octree_cells, (long long)s->nodes, (long long)s->crossings, (long long)s->shifted,
            (long long)s->inserted, (long long)s->line_points, (long long)s->vertex_points, (long long)s->corrected,
            (long long)s->correction_left, (long long)s->region_calls, (long long)s->face_calls);
    fprintf(f, "  \"quality\": {\"non_delaunay_facets\": %lld, \"min_angle\": %.6f, \"max_angle\": %.6f, "
               "\"max_radius_edge\": %.6g, \"mean_radius_edge\": %.6f, \"slivers\": %lld, "
               "\"circumcentre_inside\": %.6f, \"min_angle_histogram\": [",
            (long long)s->non_delaunay, s->min_angle, s->max_angle, s->max_radius_edge, s->mean_radius_edge,
            (long long)s->slivers, s->circumcentre_inside);
    for (int b = 0; b < 18; b++)
        fprintf(f, "%s%lld", b ? ", " : "", (long long)s->min_angle_histogram[b]);
    fprintf(f, "]}\n}\n");
    if (fclose(f) != 0) {
        remove(tmp);
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot write the statistics file: %s", path, strerror(errno));
    }
    if (rename(tmp, path) != 0) {
        remove(tmp);
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot write the statistics file: %s", path, strerror(errno));
    }
    return COG_OK;
}

int cli_mesh(int argc, char **argv)
{
    mesh_args a;
    memset(&a, 0, sizeof a);
    cli_input_options_init(&a.in);
    cog_mesh_options_init(&a.mesh);
    int r = parse(argc, argv, &a);
    if (r != COG_EXIT_OK)
        return r;
    if (same_file(a.input, a.output) || (a.stats && same_file(a.input, a.stats))) {
        cli_error("%s: expected an output other than the input, found the input itself", a.output);
        return COG_EXIT_USAGE;
    }
    cog_context ctx;
    cog_context_init(&ctx);
    ctx.memory_limit = a.in.memory_limit;
    double t0 = cli_now();
    cog_labelgrid *g = NULL;
    cog_geometry *geo = NULL;
    cog_mesh *m = NULL;
    int exit_code = COG_EXIT_FAILED;
    cog_status st = cog_read_labels(&ctx, a.input, &a.in.read, &g);
    double read_s = cli_now() - t0;
    if (st == COG_OK && (g->nx < 2 || g->ny < 2))
        st = cog_fail(&ctx, COG_ERR_FORMAT, "%s: expected at least 2 voxels along x and y, found %d x %d",
                          a.input, (int)g->nx, (int)g->ny);
    if (st == COG_OK)
        st = cog_voxel_geometry_create(&ctx, g, &geo);
    if (st == COG_OK) {
        for (int d = 0; d < 3; d++)
            a.mesh.boundary_axis[d] = g->spacing[d];
        a.mesh.face_table = g;
        st = cog_mesh_generate(&ctx, geo, &a.mesh, &m);
        if (st == COG_PARTIAL && !a.quiet)
            cli_error("%s: %s", a.input, ctx.message);
    }
    if (st != COG_OK && st != COG_PARTIAL) {
        cli_error("%s", ctx.message);
        goto done;
    }
    double t1 = cli_now();
    st = cog_write_vtu(&ctx, a.output, m);
    double write_s = cli_now() - t1;
    if (st == COG_OK && a.stats)
        st = write_stats(&ctx, a.stats, &a, g, m, read_s, write_s);
    if (st != COG_OK) {
        cli_error("%s", ctx.message);
        remove(a.output);
        goto done;
    }
    if (!a.quiet)
        print_report(&a, g, m);
    exit_code = COG_EXIT_OK;
done:
    cog_mesh_free(m);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
    return exit_code;
}
