/*
 * info.c: `cogmesh info INPUT [--json]`: what a label image holds before it
 * is meshed: size, spacing, origin, sample type, every label with its voxel
 * count and physical volume (area in 2D), and the pairs of labels that touch
 * (the face table, with the ids every output uses), the names of the
 * labels (the input's own, --label-names, --names) and the world frame;
 * per label its connected components (face neighbours, as --min-island
 * counts them), and with --min-island N how many have fewer than N voxels.
 * For an input mesh (.vtu, .vtk, .msh): its cells, every label with its
 * cell count and volume (area) summed from the cells as read, its box, its
 * interface facets and its point data.
 */
#include "cli_private.h"
#include "util_private.h"

#include <stdlib.h>
#include <string.h>

static void usage(FILE *f)
{
    fputs("usage: cogmesh info INPUT [--json] [--spacing SX,SY,SZ] [--origin X,Y,Z]\n"
          "                     [--palette FILE] [--palette-nearest] [--threshold T | --thresholds T1,T2,...]\n"
          "                     [--dims NX,NY,NZ --type T [--big-endian] [--header-bytes N]] [--max-memory SIZE]\n"
          "                     [--label-names FILE] [--names L=NAME,...] [--world ras|lps] [--flatten-layers]\n"
          "                     [--min-island N]\n"
          "       cogmesh info MESH.vtu|.vtk|.msh [--json] [--label-array NAME]\n"
          "Lists per label its connected components (voxels sharing a face: 6 neighbours in 3D,\n"
          "4 in 2D) with the largest and smallest; with --min-island N also how many have fewer\n"
          "than N voxels, which cogmesh --min-island N would give to the label they border most.\n",
          f);
}

static void print_json(const char *input, const cog_labelgrid *g, double cell, const cli_labels *l,
                       const cog_label_components *comp, int64_t min_island)
{
    printf("{\n  \"input\": ");
    cli_json_string(stdout, input);
    printf(",\n  \"dims\": [%d, %d, %d],\n", (int)g->nx, (int)g->ny, (int)g->nz);
    printf("  \"dimension\": %d,\n", g->nz == 1 ? 2 : 3);
    printf("  \"spacing\": [%.17g, %.17g, %.17g],\n", g->spacing[0], g->spacing[1], g->spacing[2]);
    printf("  \"origin\": [%.17g, %.17g, %.17g],\n", g->origin[0], g->origin[1], g->origin[2]);
    printf("  \"unit\": ");
    cli_json_string(stdout, g->unit);
    printf(",\n  \"type\": \"%s\",\n  \"voxels\": %zu,\n", cog_sample_type_name(g->type), cog_labelgrid_voxels(g));
    double lo[3], hi[3];
    cli_labels_box(l, g, lo, hi);
    printf("  \"box\": [[%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g]],\n", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
    fflush(stdout);
    cli_labels_json(stdout, l);
    int64_t total = 0, under = 0;
    for (int32_t i = 0; i < g->nlabel; i++) {
        total += comp[i].components;
        under += comp[i].under;
    }
    printf("  \"components\": %lld,\n  \"min_island\": ", (long long)total);
    if (min_island > 0)
        printf("%lld,\n  \"islands\": %lld,\n", (long long)min_island, (long long)under);
    else
        printf("null,\n");
    printf("  \"labels\": [");
    for (int32_t i = 0; i < g->nlabel; i++) {
        printf("%s\n    {\"label\": %d, \"voxels\": %lld, \"volume\": %.17g, \"components\": %lld, "
               "\"largest\": %lld, \"smallest\": %lld, ", i ? "," : "", (int)g->label_value[i],
               (long long)g->label_voxels[i], (double)g->label_voxels[i] * cell, (long long)comp[i].components,
               (long long)comp[i].largest, (long long)comp[i].smallest);
        if (min_island > 0)
            printf("\"islands\": %lld, \"island_voxels\": %lld, ", (long long)comp[i].under,
                   (long long)comp[i].under_voxels);
        printf("\"name\": ");
        const char *name = cog_label_names_get(&l->names, g->label_value[i]);
        if (name)
            cli_json_string(stdout, name);
        else
            fputs("null", stdout);
        putchar('}');
    }
    printf("\n  ],\n  \"faces\": [");
    for (int32_t f = 0; f < g->nface; f++)
        printf("%s\n    {\"id\": %d, \"labels\": [%d, %d]}", f ? "," : "", (int)f, (int)g->face_label[2 * f],
               (int)g->face_label[2 * f + 1]);
    printf("\n  ]\n}\n");
}

static void print_text(const char *input, const cog_labelgrid *g, double cell, const cli_labels *l,
                       const cog_label_components *comp, int64_t min_island)
{
    const char *u = g->unit[0] ? g->unit : "(unit unknown)";
    printf("input     %s\n", input);
    if (g->nz == 1)
        printf("dims      %d x %d (2D, %zu pixels)\n", (int)g->nx, (int)g->ny, cog_labelgrid_voxels(g));
    else
        printf("dims      %d x %d x %d (%zu voxels)\n", (int)g->nx, (int)g->ny, (int)g->nz,
               cog_labelgrid_voxels(g));
    printf("spacing   %g %g %g %s\n", g->spacing[0], g->spacing[1], g->spacing[2], u);
    printf("origin    %g %g %g\n", g->origin[0], g->origin[1], g->origin[2]);
    printf("frame     %s (%s)\n", l->frame[0] ? l->frame : "none", l->frame_source);
    if (l->converted_from[0]) {
        double lo[3], hi[3];
        cli_labels_box(l, g, lo, hi);
        printf("box       %g %g %g to %g %g %g (voxel centres, in %s)\n", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2],
               l->frame);
    }
    printf("type      %s\n", cog_sample_type_name(g->type));
    printf("labels    %d\n", (int)g->nlabel);
    char under_head[32] = "";
    if (min_island > 0)
        snprintf(under_head, sizeof under_head, "under %lld", (long long)min_island);
    printf("  %12s %14s %16s %10s %12s %12s %12s  %s\n", "label", g->nz == 1 ? "pixels" : "voxels",
           g->nz == 1 ? "area" : "volume", "components", "largest", "smallest", under_head,
           l->names.n ? "name" : "");
    int64_t total = 0, under = 0, under_voxels = 0;
    for (int32_t i = 0; i < g->nlabel; i++) {
        const char *name = cog_label_names_get(&l->names, g->label_value[i]);
        char nunder[32] = "";
        if (min_island > 0)
            snprintf(nunder, sizeof nunder, "%lld", (long long)comp[i].under);
        printf("  %12d %14lld %16.6g %10lld %12lld %12lld %12s  %s\n", (int)g->label_value[i],
               (long long)g->label_voxels[i], (double)g->label_voxels[i] * cell, (long long)comp[i].components,
               (long long)comp[i].largest, (long long)comp[i].smallest, nunder, name ? name : "");
        total += comp[i].components;
        under += comp[i].under;
        under_voxels += comp[i].under_voxels;
    }
    for (int32_t i = 0; i < l->nabsent; i++)
        printf("  %12d %14s %16s  %s (named at %s, not in the image)\n", (int)l->absent[i]->label, "-", "-",
               l->absent[i]->name, l->absent[i]->where);
    if (min_island > 0)
        printf("islands   %lld of %lld components under %lld %s (%lld %s)\n", (long long)under, (long long)total,
               (long long)min_island, g->nz == 1 ? "pixels" : "voxels", (long long)under_voxels,
               g->nz == 1 ? "pixels" : "voxels");
    else
        printf("components %lld\n", (long long)total);
    printf("faces     %d\n", (int)g->nface);
    for (int32_t f = 0; f < g->nface; f++) {
        const char *a = cog_label_names_get(&l->names, g->face_label[2 * f]);
        const char *b = cog_label_names_get(&l->names, g->face_label[2 * f + 1]);
        printf("  %6d  %d | %d", (int)f, (int)g->face_label[2 * f], (int)g->face_label[2 * f + 1]);
        if (a || b)
            printf("  (%s | %s)", a ? a : "-", b ? b : "-");
        putchar('\n');
    }
}

/* An input mesh: read, its summary from its mesh geometry (every
 * boundary facet counted as an interface). */
static int mesh_info(const char *input, const char *label_array, bool json, const cog_label_names *names)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_input mi;
    cog_geometry *g = NULL;
    cog_status st = cog_read_mesh(&ctx, input, label_array, &mi);
    if (st == COG_OK)
        st = cog_mesh_geometry_create(&ctx, mi.dim, mi.npoint, mi.xyz, mi.ncell, mi.cells, mi.label, INT32_MIN, &g);
    if (st != COG_OK) {
        if (strstr(ctx.message, input))
            cli_error("%s", ctx.message);
        else
            cli_error("%s: %s", input, ctx.message);
        cog_mesh_input_free(&mi);
        return COG_EXIT_FAILED;
    }
    const cog_mesh_geometry_info *info = cog_mesh_geometry_get_info(g);
    const char *cells = mi.dim == 3 ? "tetrahedra" : "triangles";
    if (json) {
        printf("{\n  \"input\": ");
        cli_json_string(stdout, input);
        printf(",\n  \"dimension\": %d,\n  \"points\": %lld,\n  \"cells\": %lld,\n  \"flat_cells\": %lld,\n",
               (int)mi.dim, (long long)mi.npoint, (long long)info->cells, (long long)info->flat_cells);
        printf("  \"labels_from\": ");
        cli_json_string(stdout, mi.label_source);
        printf(",\n  \"box\": [[%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g]],\n", g->lo[0], g->lo[1], g->lo[2],
               g->hi[0], g->hi[1], g->hi[2]);
        printf("  \"interface_facets\": %lld,\n  \"interface_edge\": %.17g,\n  \"labels\": [",
               (long long)info->interface_facets, info->interface_edge);
        for (int32_t i = 0; i < info->nlabel; i++) {
            printf("%s\n    {\"label\": %d, \"cells\": %lld, \"volume\": %.17g, \"name\": ", i ? "," : "",
                   (int)info->label_value[i], (long long)info->label_cells[i], info->label_volume[i]);
            const char *name = cog_label_names_get(names, info->label_value[i]);
            if (name)
                cli_json_string(stdout, name);
            else
                fputs("null", stdout);
            putchar('}');
        }
        printf("\n  ],\n  \"point_data\": [");
        for (int32_t f = 0; f < mi.nfield; f++) {
            printf("%s", f ? ", " : "");
            cli_json_string(stdout, mi.field[f].name);
        }
        printf("]\n}\n");
    } else {
        printf("input     %s\n", input);
        printf("mesh      %dD, %lld %s (%lld flat ones dropped), %lld points\n", (int)mi.dim, (long long)info->cells,
               cells, (long long)info->flat_cells, (long long)mi.npoint);
        printf("labels    %d, from the %s\n", (int)info->nlabel, mi.label_source);
        printf("box       %g %g %g to %g %g %g\n", g->lo[0], g->lo[1], g->lo[2], g->hi[0], g->hi[1], g->hi[2]);
        printf("  %12s %14s %16s  %s\n", "label", cells, mi.dim == 3 ? "volume" : "area", names->n ? "name" : "");
        for (int32_t i = 0; i < info->nlabel; i++) {
            const char *name = cog_label_names_get(names, info->label_value[i]);
            printf("  %12d %14lld %16.9g  %s\n", (int)info->label_value[i], (long long)info->label_cells[i],
                   info->label_volume[i], name ? name : "");
        }
        printf("interfaces %lld facets (outer boundary included), mean edge %g\n", (long long)info->interface_facets,
               info->interface_edge);
        printf("point data");
        for (int32_t f = 0; f < mi.nfield; f++)
            printf(" %s", mi.field[f].name);
        printf("%s\n", mi.nfield ? "" : " none");
    }
    cog_geometry_free(g);
    cog_mesh_input_free(&mi);
    return COG_EXIT_OK;
}

int cli_info(int argc, char **argv)
{
    cli_input_options in;
    cli_input_options_init(&in);
    const char *input = NULL;
    bool json = false;
    const char *label_array = NULL;
    for (int i = 1; i < argc; i++) {
        int r = cli_parse_input_option(&in, argc, argv, &i);
        if (r < 0)
            return COG_EXIT_USAGE;
        if (r > 0)
            continue;
        if (strcmp(argv[i], "--json") == 0) {
            json = true;
        } else if (strcmp(argv[i], "--label-array") == 0 && i + 1 < argc) {
            label_array = argv[++i];
        } else if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            usage(stdout);
            return COG_EXIT_OK;
        } else if (argv[i][0] == '-' && argv[i][1]) {
            cli_error("info: unknown option \"%s\" (see cogmesh info --help)", argv[i]);
            return COG_EXIT_USAGE;
        } else if (input) {
            cli_error("info: expected one input, found a second one, \"%s\"", argv[i]);
            return COG_EXIT_USAGE;
        } else {
            input = argv[i];
        }
    }
    if (!input) {
        cli_error("info: expected an input image, stack or folder, found none (see cogmesh info --help)");
        return COG_EXIT_USAGE;
    }
    int code = cli_input_options_load(&in);
    if (code != COG_EXIT_OK) {
        cli_input_options_free(&in);
        return code;
    }
    if (cog_is_mesh_path(input) && cli_image_only_option(&in)) {
        cli_error("%s: expected a label image for %s, found a mesh, whose regions are its cells' labels", input,
                  cli_image_only_option(&in));
        cli_input_options_free(&in);
        return COG_EXIT_FAILED;
    }
    if (cog_is_mesh_path(input)) {
        code = mesh_info(input, label_array, json, &in.given);
        cli_input_options_free(&in);
        return code;
    }
    cog_context ctx;
    cog_context_init(&ctx);
    ctx.memory_limit = in.memory_limit;
    ctx.memory_budget = cli_memory_budget(&in, 1);
    cog_labelgrid *g = NULL;
    cli_labels l;
    int64_t min_island = in.min_island;
    cog_status st = cli_labels_read(&ctx, input, &in, &g, &l);
    cli_input_options_free(&in);
    cog_label_components *comp = NULL;
    if (st == COG_OK) {
        comp = calloc((size_t)g->nlabel, sizeof *comp);
        st = comp ? cog_labelgrid_components(&ctx, g, COG_CONNECT_FACE, min_island, comp)
                  : cog_fail(&ctx, COG_ERR_NOMEM, "%s: out of memory for the components of %d labels", input,
                             (int)g->nlabel);
        if (st != COG_OK)
            cli_labels_free(&l);
    }
    if (st != COG_OK) {
        cli_error("%s", ctx.message);
        free(comp);
        cog_labelgrid_free(g);
        return COG_EXIT_FAILED;
    }
    if (l.meta.note[0])
        cli_error("note: %s: %s", input, l.meta.note);
    double cell = g->spacing[0] * g->spacing[1] * (g->nz == 1 ? 1.0 : g->spacing[2]);
    if (json)
        print_json(input, g, cell, &l, comp, min_island);
    else
        print_text(input, g, cell, &l, comp, min_island);
    free(comp);
    cli_labels_free(&l);
    cog_labelgrid_free(g);
    return COG_EXIT_OK;
}
