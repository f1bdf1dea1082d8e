/*
 * cogmesh_bench.c: the benchmark driver, `cogmesh-bench SUBCOMMAND ...`.
 * Each subcommand prints its figures with its last line in key=value form,
 * so that the scripts beside it can put them next to the peers' figures.
 */
#include <stdio.h>
#include <string.h>

int bench_load(int argc, char **argv);
int bench_geometry(int argc, char **argv);
int bench_mesh_geometry(int argc, char **argv);
int bench_delaunay(int argc, char **argv);
int bench_delaunay2(int argc, char **argv);
int bench_delaunay_gen(int argc, char **argv);
int bench_mesh(int argc, char **argv);
int bench_meshstats(int argc, char **argv);
int bench_voxels(int argc, char **argv);

typedef struct subcommand {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *help;
} subcommand;

static const subcommand commands[] = {
    {"load", bench_load, "load FILE [--threads N]: read a label stack (seconds, voxels/s)"},
    {"geometry", bench_geometry, "geometry [...]: region and face calls per second"},
    {"mesh-geometry", bench_mesh_geometry, "mesh-geometry MESH [--points N]: a mesh as the geometry: region and face per second"},
    {"delaunay", bench_delaunay, "delaunay FILE: 3D Delaunay of float64 xyz triples"},
    {"delaunay2", bench_delaunay2, "delaunay2 FILE: 2D Delaunay of float64 xy pairs"},
    {"delaunay-gen", bench_delaunay_gen, "delaunay-gen KIND N FILE: write a point file"},
    {"mesh", bench_mesh, "mesh --shape S --n N [--size H] [--boundary-size H]: mesh a synthetic volume"},
    {"meshstats", bench_meshstats, "meshstats --shape S --n N FILE: the same figures for a peer's mesh"},
    {"voxels", bench_voxels, "voxels FILE: the bytes a label image and its voxel geometry hold, and the peak"},
};

int main(int argc, char **argv)
{
    if (argc >= 2) {
        for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
            if (strcmp(argv[1], commands[i].name) == 0)
                return commands[i].run(argc - 1, argv + 1);
    }
    fprintf(stderr, "usage: cogmesh-bench SUBCOMMAND ...\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(stderr, "  %s\n", commands[i].help);
    return 2;
}
