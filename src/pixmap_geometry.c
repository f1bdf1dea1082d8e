/*
 * pixmap_geometry.c: a colour image as a 2D geometry (Schmelzer §4,
 * "graphical input data (pixel maps)"): pixels are mapped to labels through
 * a palette (cog_palette_map: exact colours, or the nearest palette colour
 * for lossy images), then classified bilinearly like any label grid.
 */
#include "geometry_private.h"

#include <string.h>

cog_status cog_pixmap_geometry_create(cog_context *ctx, const uint8_t *pixels, int32_t width,
                                      int32_t height, int channels, const cog_palette *pal,
                                      int nearest, const double spacing[2],
                                      const double origin[2], cog_geometry **out)
{
    *out = NULL;
    if (!pixels)
        return cog_fail(ctx, COG_ERR_ARG, "pixmap geometry: no pixels were given");
    if (channels != 3 && channels != 4)
        return cog_fail(ctx, COG_ERR_ARG,
                        "pixmap geometry: expected 3 (RGB) or 4 (RGBA) channels, found %d", channels);
    if (width < 2 || height < 2)
        return cog_fail(ctx, COG_ERR_ARG,
                        "pixmap geometry: expected at least 2x2 pixels, found %dx%d", (int)width,
                        (int)height);
    cog_labelgrid *grid = NULL;
    cog_status st = cog_labelgrid_create(ctx, width, height, 1, &grid);
    if (st)
        return st;
    grid->type = COG_SAMPLE_I32;
    for (int d = 0; d < 2; d++) {
        if (spacing)
            grid->spacing[d] = spacing[d];
        if (origin)
            grid->origin[d] = origin[d];
    }
    st = cog_labelgrid_check(ctx, grid);
    if (!st)
        st = cog_palette_map(ctx, pal, nearest, pixels, cog_labelgrid_voxels(grid), channels,
                             (int32_t *)grid->codes, NULL, "pixmap geometry");
    if (!st)
        st = cog_labelgrid_analyze(ctx, grid);
    cog_geometry *g = NULL;
    if (!st)
        st = cog_voxel_geometry_create(ctx, grid, &g);
    if (st) {
        cog_labelgrid_free(grid);
        return st;
    }
    cog_voxel_geometry_own_grid(g, grid);
    *out = g;
    return COG_OK;
}
