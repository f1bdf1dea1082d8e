/*
 * main.c: the cogmesh executable's entry: dispatches to the commands.
 */
#include "cli_private.h"

#include <string.h>

static void usage(FILE *f)
{
    cli_mesh_usage(f);
    fputs("       cogmesh info INPUT [--json]   describe a label image: size, spacing, labels, pairs\n"
          "       cogmesh --version\n"
          "INPUT is a (multi-page) TIFF stack, a folder or pattern of slices, NIfTI (.nii,\n"
          ".nii.gz), MetaImage (.mha, .mhd), NRRD (.nrrd, .nhdr), INR (.inr, .inr.gz), a 2D\n"
          "image (PNG, JPEG, BMP, ...; colours map to labels with --palette FILE), or a raw\n"
          "volume with --dims NX,NY,NZ --type T. Intensities become labels with --threshold T\n"
          "or --thresholds T1,T2,... Sizes are in the physical units of the spacing.\n",
          f);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return COG_EXIT_USAGE;
    }
    const char *cmd = argv[1];
    if (strcmp(cmd, "info") == 0)
        return cli_info(argc - 1, argv + 1);
    if (strcmp(cmd, "--version") == 0) {
        printf("cogmesh %s\n", COG_VERSION_STRING);
        return COG_EXIT_OK;
    }
    if (strcmp(cmd, "-h") == 0 || strcmp(cmd, "--help") == 0) {
        usage(stdout);
        return COG_EXIT_OK;
    }
    return cli_mesh(argc - 1, argv + 1);
}
