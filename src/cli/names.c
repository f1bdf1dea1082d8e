/*
 * names.c: what the labels of an input are called and which world frame
 * its mesh is in. The input's own names (3D Slicer segments, palette
 * names) come first, --label-names FILE over them, --names L=NAME,... over
 * both; names of labels the image does not have are reported, not fatal.
 * The frame is the input's own unless --world asks for RAS or LPS, which
 * moves the mesh (an input without an anatomical frame is refused then).
 */
#include "cli_private.h"
#include "util_private.h"

#include <stdlib.h>
#include <string.h>

void cli_labels_free(cli_labels *l)
{
    cog_image_meta_free(&l->meta);
    cog_label_names_free(&l->names);
    free(l->absent);
    memset(l, 0, sizeof *l);
}

cog_status cli_labels_read(cog_context *ctx, const char *input, const cli_input_options *in, cog_labelgrid **g,
                           cli_labels *l)
{
    memset(l, 0, sizeof *l);
    cog_status st = cog_read_labels_meta(ctx, input, &in->read, g, &l->meta);
    if (st == COG_OK)
        st = cog_label_names_merge(ctx, &l->names, &l->meta.names);
    if (st == COG_OK)
        st = cog_label_names_merge(ctx, &l->names, &in->given);
    if (st == COG_OK && l->names.n > 0) {
        l->absent = calloc((size_t)l->names.n, sizeof *l->absent);
        if (!l->absent)
            st = cog_fail(ctx, COG_ERR_NOMEM, "%s: out of memory for the label names", input);
        for (int32_t i = 0; st == COG_OK && i < l->names.n; i++)
            if (cog_labelgrid_label_index(*g, l->names.entry[i].label) == COG_NONE)
                l->absent[l->nabsent++] = &l->names.entry[i];
    }
    if (st == COG_OK) {
        snprintf(l->frame, sizeof l->frame, "%s", l->meta.frame);
        snprintf(l->frame_source, sizeof l->frame_source, "%s", l->meta.frame_source);
    }
    if (st == COG_OK && in->world) {
        int sign[3];
        if (!cog_frame_signs(l->meta.frame, sign)) {
            if (l->meta.frame[0])
                st = cog_fail(ctx, COG_ERR_ARG, "%s: expected an anatomical world frame for --world %s, found %s (%s)",
                              input, in->world, l->meta.frame, l->meta.frame_source);
            else
                st = cog_fail(ctx, COG_ERR_ARG, "%s: expected an input with a world frame for --world %s, found "
                              "none (%s)", input, in->world, l->meta.frame_source);
        } else if (strcmp(l->meta.frame, in->world) != 0) {
            snprintf(l->converted_from, sizeof l->converted_from, "%s", l->meta.frame);
            snprintf(l->frame, sizeof l->frame, "%s", in->world);
            snprintf(l->frame_source, sizeof l->frame_source, "moved by --world from the input's %s; %s",
                     l->meta.frame, l->meta.frame_source);
        }
    }
    if (st != COG_OK) {
        cog_labelgrid_free(*g);
        *g = NULL;
        cli_labels_free(l);
    }
    return st;
}

cog_status cli_labels_convert(cog_context *ctx, const cli_labels *l, cog_mesh *m)
{
    if (!l->converted_from[0])
        return COG_OK;
    return cog_mesh_convert_frame(ctx, m, l->converted_from, l->frame);
}

void cli_labels_notes(const char *input, const cli_labels *l)
{
    if (l->meta.note[0])
        cli_error("note: %s: %s", input, l->meta.note);
    if (l->nabsent == 0)
        return;
    char list[1024];
    size_t k = 0;
    int shown = l->nabsent < 4 ? (int)l->nabsent : 3;
    for (int i = 0; i < shown && k < sizeof list; i++) {
        int n = snprintf(list + k, sizeof list - k, "%s%d \"%.60s\" (%.200s)", i ? ", " : "",
                         (int)l->absent[i]->label, l->absent[i]->name, l->absent[i]->where);
        k += n > 0 ? (size_t)n : 0;
    }
    if (l->nabsent > shown && k < sizeof list)
        snprintf(list + k, sizeof list - k, " and %d more", (int)(l->nabsent - shown));
    cli_error("note: %s has no voxel of %d named label%s: %s", input, (int)l->nabsent, l->nabsent == 1 ? "" : "s",
              list);
}

void cli_labels_json(FILE *f, const cli_labels *l)
{
    fprintf(f, "  \"world_frame\": {\"frame\": ");
    cli_json_string(f, l->frame[0] ? l->frame : "none");
    fprintf(f, ", \"source\": ");
    cli_json_string(f, l->frame_source);
    fprintf(f, ", \"converted_from\": ");
    if (l->converted_from[0])
        cli_json_string(f, l->converted_from);
    else
        fputs("null", f);
    fprintf(f, "},\n  \"label_names\": {\"named\": %d, \"note\": ", (int)l->names.n);
    cli_json_string(f, l->meta.note);
    fprintf(f, ", \"absent\": [");
    for (int32_t i = 0; i < l->nabsent; i++) {
        fprintf(f, "%s{\"label\": %d, \"name\": ", i ? ", " : "", (int)l->absent[i]->label);
        cli_json_string(f, l->absent[i]->name);
        fprintf(f, ", \"where\": ");
        cli_json_string(f, l->absent[i]->where);
        fputc('}', f);
    }
    fprintf(f, "]},\n");
}

void cli_labels_box(const cli_labels *l, const cog_labelgrid *g, double lo[3], double hi[3])
{
    int32_t n[3] = {g->nx, g->ny, g->nz};
    int a[3] = {1, 1, 1}, b[3] = {1, 1, 1};
    bool convert = l->converted_from[0] && cog_frame_signs(l->converted_from, a) && cog_frame_signs(l->frame, b);
    for (int d = 0; d < 3; d++) {
        lo[d] = g->origin[d];
        hi[d] = g->origin[d] + (double)(n[d] - 1) * g->spacing[d];
        if (convert && a[d] != b[d]) {
            double t = lo[d];
            lo[d] = hi[d] == 0 ? 0 : -hi[d];
            hi[d] = t == 0 ? 0 : -t;
        }
    }
}
