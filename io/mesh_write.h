/*
 * mesh_write.h: writers of cog_mesh in the formats solvers read (declared
 * by the files that implement them; cog_write_vtu is in cogmesh_io.h).
 */
#ifndef COG_MESH_WRITE_H
#define COG_MESH_WRITE_H

#include "cogmesh.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifdef __cplusplus
}
#endif
#endif
