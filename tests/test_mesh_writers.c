/*
 * test_mesh_writers.c: every mesh format written from real meshes (the
 * mesher on data-synth grids: two touching balls, shells with a negative
 * label and the kept background reaching the box, a 2D geological profile)
 * and read back by real readers: meshio (python3-meshio) for vtu, vtk,
 * msh 4.1 and 2.2, Medit, Abaqus, STL, PLY and OBJ; Gmsh itself (gmsh)
 * loading .msh and .mesh and saving them again; Python's XML parser for
 * SVG. Each read-back is compared with the cog_mesh exactly: point and
 * element counts, per-label cell counts and volumes (from the read-back
 * coordinates, within 1e-9), per-face-id facet counts and fluxes, and the
 * volume each label's surface encloses (which fails if a facet or an
 * Abaqus face number is oriented or chosen wrongly). Also: format choice
 * and its errors, missing folders, a full device, a file size limit, no
 * partial files, byte-identical repeated output.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "cogmesh_io.h"
#include "mesh_write.h"
#include "mesh_write_private.h"
#include "synth.h"
#include "testlib_mesh.h"
#include "testlib_scratch.h"
#include "testlib_vtk.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

/* ---- the read-back script ---------------------------------------------- */

/* Reads one file with meshio (or, for the STL solids, Abaqus surfaces and
 * SVG, with plain parsing next to it) and prints what it found, one record
 * a line:
 *   points N | block TYPE N | group KIND KEY COUNT SUM ABS
 *   name NAME TAG DIM | pair FACE INSIDE BEYOND | dimension KIND VALUE
 *   badnormals N | fill KEY RRGGBB
 * KIND is cell or facet; SUM is the signed measure of the group's elements
 * from the coordinates read back (volume; for facets the flux a.(b x c)/6,
 * in 2D (a x b)/2, whose sums over a label's surface give its volume), ABS
 * the sum of absolute values. */
static const char *const readback_py[] = {
    "import sys, re\n",
    "try:\n",
    "    import numpy as np\n",
    "    import meshio\n",
    "except Exception as e:\n",
    "    print('missing meshio (Debian package python3-meshio): %s' % e)\n",
    "    sys.exit(3)\n",
    "groups = {}\n",
    "dim = 3\n",
    "def add(kind, key, vals):\n",
    "    g = groups.setdefault((kind, str(key)), [0, 0.0, 0.0])\n",
    "    g[0] += len(vals); g[1] += float(np.sum(vals)); g[2] += float(np.sum(np.abs(vals)))\n",
    "def measure(P, t, c):\n",
    "    c = np.asarray(c, dtype=int)\n",
    "    a = P[c[:, 0]]; b = P[c[:, 1]]\n",
    "    if t == 'tetra':\n",
    "        e = P[c[:, 2]]; d = P[c[:, 3]]\n",
    "        return np.einsum('ij,ij->i', np.cross(b - a, e - a), d - a) / 6\n",
    "    if t == 'triangle' and dim == 3:\n",
    "        e = P[c[:, 2]]\n",
    "        return np.einsum('ij,ij->i', a, np.cross(b, e)) / 6\n",
    "    if t == 'triangle':\n",
    "        e = P[c[:, 2]]\n",
    "        return ((b - a)[:, 0] * (e - a)[:, 1] - (b - a)[:, 1] * (e - a)[:, 0]) / 2\n",
    "    if t == 'line':\n",
    "        return (a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]) / 2\n",
    "    raise ValueError('unexpected cell type ' + t)\n",
    "def finish():\n",
    "    for (kind, key), g in sorted(groups.items()):\n",
    "        print('group', kind, key, g[0], repr(g[1]), repr(g[2]))\n",
    "def one(fmt, path, d):\n",
    "    global groups, dim\n",
    "    groups = {}\n",
    "    dim = d\n",
    "    if fmt == 'svg':\n",
    "        import xml.etree.ElementTree as ET\n",
    "        ns = '{http://www.w3.org/2000/svg}'\n",
    "        root = ET.parse(path).getroot()\n",
    "        for g in root.iter(ns + 'g'):\n",
    "            gid = g.get('id', '')\n",
    "            if not gid.startswith('label_'): continue\n",
    "            print('fill', gid, g.get('fill').lstrip('#'))\n",
    "            tri = []\n",
    "            for p in g.findall(ns + 'polygon'):\n",
    "                tri.append([[float(v) for v in xy.split(',')] for xy in p.get('points').split()])\n",
    "            T = np.array(tri, dtype=float).reshape(-1, 3, 2)\n",
    "            u = T[:, 1] - T[:, 0]; w = T[:, 2] - T[:, 0]\n",
    "            add('cell', gid, (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]) / 2)\n",
    "        for p in root.iter(ns + 'path'):\n",
    "            seg = re.findall(r'M(\\S+) (\\S+) L(\\S+) (\\S+)', p.get('d'))\n",
    "            S = np.array(seg, dtype=float).reshape(-1, 4)\n",
    "            add('facet', p.get('id'), (S[:, 0] * S[:, 3] - S[:, 2] * S[:, 1]) / 2)\n",
    "        finish(); return\n",
    "    io = {'vtu': 'vtu', 'vtk': 'vtk', 'msh': 'gmsh', 'mshgeo': 'gmsh', 'mesh': 'medit', 'inp': 'abaqus',\n",
    "          'stl': 'stl', 'ply': 'ply', 'obj': 'obj'}[fmt]\n",
    "    m = meshio.read(path, file_format=io)\n",
    "    P = np.asarray(m.points, dtype=float)\n",
    "    if P.shape[1] == 2: P = np.hstack([P, np.zeros((len(P), 1))])\n",
    "    print('points', len(P))\n",
    "    counts = {}\n",
    "    for blk in m.cells: counts[blk.type] = counts.get(blk.type, 0) + len(blk.data)\n",
    "    for t in sorted(counts): print('block', t, counts[t])\n",
    "    cell_type = 'tetra' if dim == 3 else 'triangle'\n",
    "    seen = set(); dims = set()\n",
    "    for i, blk in enumerate(m.cells):\n",
    "        kind = 'cell' if blk.type == cell_type else 'facet'\n",
    "        meas = measure(P, blk.type, blk.data)\n",
    "        if io in ('vtu', 'vtk'):\n",
    "            keys = m.cell_data['label' if kind == 'cell' else 'face'][i]\n",
    "            for v in np.unique(m.cell_data['dimension'][i]): dims.add((kind, int(v)))\n",
    "            if kind == 'facet':\n",
    "                t = np.stack([m.cell_data['face'][i], m.cell_data['label'][i], m.cell_data['label_beyond'][i]], 1)\n",
    "                for r in np.unique(t, axis=0): seen.add(tuple(int(x) for x in r))\n",
    "        elif io == 'gmsh': keys = m.cell_data['gmsh:geometrical' if fmt == 'mshgeo' else 'gmsh:physical'][i]\n",
    "        elif io == 'medit': keys = m.cell_data['medit:ref'][i]\n",
    "        elif io == 'ply':\n",
    "            keys = m.cell_data['face'][i]\n",
    "            t = np.stack([m.cell_data['face'][i], m.cell_data['label_inside'][i], m.cell_data['label_beyond'][i]], 1)\n",
    "            for r in np.unique(t, axis=0): seen.add(tuple(int(x) for x in r))\n",
    "        elif io == 'obj': keys = np.asarray(m.cell_data['obj:group_ids'][i])\n",
    "        else: continue\n",
    "        keys = np.asarray(keys).reshape(-1)\n",
    "        for k in np.unique(keys): add(kind, int(k), meas[keys == k])\n",
    "    for r in sorted(seen): print('pair', *r)\n",
    "    for d in sorted(dims): print('dimension', *d)\n",
    "    if io == 'gmsh':\n",
    "        for name, v in sorted(m.field_data.items()): print('name', name, int(v[0]), int(v[1]))\n",
    "    if io == 'abaqus':\n",
    "        for name, lst in sorted(m.cell_sets.items()):\n",
    "            if not name.startswith('LABEL_'): continue\n",
    "            for i, idx in enumerate(lst):\n",
    "                if len(idx): add('cell', name, measure(P, m.cells[i].type, m.cells[i].data[idx]))\n",
    "        surf = {}; cur = None\n",
    "        for line in open(path):\n",
    "            s = line.strip()\n",
    "            if s.startswith('**'): continue\n",
    "            if s.startswith('*'):\n",
    "                cur = None; up = s.upper().replace(' ', '')\n",
    "                if up.startswith('*SURFACE,'):\n",
    "                    par = dict(p.split('=', 1) for p in up.split(',')[1:] if '=' in p)\n",
    "                    if par.get('TYPE', 'ELEMENT') != 'ELEMENT': raise ValueError('surface type ' + par['TYPE'])\n",
    "                    cur = surf.setdefault(par['NAME'], [])\n",
    "                continue\n",
    "            if cur is not None and s: cur.append([x.strip() for x in s.split(',')])\n",
    "        # Outward node order of each Abaqus face: C3D4 S1 = 1-2-3, S2 = 1-4-2, S3 = 2-4-3, S4 = 3-4-1;\n",
    "        # CPS3 S1 = 1-2, S2 = 2-3, S3 = 3-1.\n",
    "        out3 = {'S1': (0, 2, 1), 'S2': (0, 1, 3), 'S3': (1, 2, 3), 'S4': (2, 0, 3)}\n",
    "        out2 = {'S1': (0, 1), 'S2': (1, 2), 'S3': (2, 0)}\n",
    "        for name, entries in sorted(surf.items()):\n",
    "            for elset, side in entries:\n",
    "                for i, idx in enumerate(m.cell_sets[elset]):\n",
    "                    if not len(idx): continue\n",
    "                    blk = m.cells[i]\n",
    "                    fl = list((out3 if blk.type == 'tetra' else out2)[side])\n",
    "                    add('facet', name, measure(P, 'triangle' if dim == 3 else 'line', blk.data[idx][:, fl]))\n",
    "    if io == 'stl':\n",
    "        T = m.cells[0].data\n",
    "        n = np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]])\n",
    "        print('badnormals', int(np.sum(np.einsum('ij,ij->i', n, m.cell_data['facet_normals'][0]) <= 0)))\n",
    "        cur = None; vs = []; solids = {}\n",
    "        for line in open(path):\n",
    "            t = line.split()\n",
    "            if not t: continue\n",
    "            if t[0] == 'solid': cur = t[1]; solids.setdefault(cur, [])\n",
    "            elif t[0] == 'vertex': vs.append([float(x) for x in t[1:4]])\n",
    "            elif t[0] == 'endfacet': solids[cur].append(vs[-3:]); vs = []\n",
    "        for name, tri in sorted(solids.items()):\n",
    "            Q = np.array(tri, dtype=float).reshape(-1, 3)\n",
    "            add('facet', name, measure(Q, 'triangle', np.arange(len(Q)).reshape(-1, 3)))\n",
    "    finish()\n",
    "args = sys.argv[1:]\n",
    "for k in range(0, len(args), 3):\n",
    "    print('file', args[k + 1])\n",
    "    try:\n",
    "        one(args[k], args[k + 1], int(args[k + 2]))\n",
    "    except Exception as e:\n",
    "        print('error', repr(e).replace(chr(10), ' '))\n",
    "    print('end', args[k + 1])\n",
    NULL};

/* ---- readers ------------------------------------------------------------ */

typedef struct rb_group {
    char kind[8];
    char key[96];
    long long count;
    double sum, abs;
} rb_group;

typedef struct readback {
    long long points;
    int nblock;
    char btype[8][16];
    long long bcount[8];
    int ngroup;
    rb_group g[256];
    int nname;
    char name[256][96];
    int name_tag[256], name_dim[256];
    int npair;
    int pair[256][3];
    int ndimension;
    char dim_kind[4][8];
    int dim_value[4];
    long long badnormals;
    int nfill;
    char fill_key[64][96];
    unsigned fill[64];
} readback;

static const char *script_path(void)
{
    static char path[4096];
    if (!path[0]) {
        test_scratch_path("readback.py", path, sizeof path);
        FILE *f = fopen(path, "w");
        if (!f)
            fail_msg("cannot write %s: %s", path, strerror(errno));
        for (int i = 0; readback_py[i]; i++)
            fputs(readback_py[i], f);
        if (fclose(f) != 0)
            fail_msg("cannot write %s: %s", path, strerror(errno));
    }
    return path;
}

static void require_tools(void)
{
    static int checked;
    if (checked)
        return;
    if (test_run("/usr/bin/python3 -c 'import numpy, meshio' > /dev/null 2>&1") != 0)
        fail_msg("meshio cannot be imported by /usr/bin/python3: install the Debian package python3-meshio");
    if (test_run("gmsh -version > /dev/null 2>&1") != 0)
        fail_msg("gmsh cannot be run: install the Debian package gmsh");
    checked = 1;
}

static void parse_line(readback *r, const char *line)
{
    char b[96], t16[16], k8[8];
    long long n;
    double s, ab;
    unsigned u;
    int t, d, x, y, z;
    if (sscanf(line, "points %lld", &n) == 1) {
        r->points = n;
    } else if (sscanf(line, "block %15s %lld", t16, &n) == 2 && r->nblock < 8) {
        memcpy(r->btype[r->nblock], t16, sizeof t16);
        r->bcount[r->nblock++] = n;
    } else if (sscanf(line, "group %7s %95s %lld %lf %lf", k8, b, &n, &s, &ab) == 5 && r->ngroup < 256) {
        rb_group *g = &r->g[r->ngroup++];
        memcpy(g->kind, k8, sizeof k8);
        memcpy(g->key, b, sizeof b);
        g->count = n;
        g->sum = s;
        g->abs = ab;
    } else if (sscanf(line, "name %95s %d %d", b, &t, &d) == 3 && r->nname < 256) {
        memcpy(r->name[r->nname], b, sizeof b);
        r->name_tag[r->nname] = t;
        r->name_dim[r->nname++] = d;
    } else if (sscanf(line, "pair %d %d %d", &x, &y, &z) == 3 && r->npair < 256) {
        r->pair[r->npair][0] = x;
        r->pair[r->npair][1] = y;
        r->pair[r->npair++][2] = z;
    } else if (sscanf(line, "dimension %7s %d", k8, &d) == 2 && r->ndimension < 4) {
        memcpy(r->dim_kind[r->ndimension], k8, sizeof k8);
        r->dim_value[r->ndimension++] = d;
    } else if (sscanf(line, "badnormals %lld", &n) == 1) {
        r->badnormals = n;
    } else if (sscanf(line, "fill %95s %x", b, &u) == 2 && r->nfill < 64) {
        memcpy(r->fill_key[r->nfill], b, sizeof b);
        r->fill[r->nfill++] = u;
    }
}

/* One file to read back: its kind (as the script names it), path and the
 * mesh dimension; the report lands in r. */
typedef struct rb_job {
    const char *fmt;
    char path[4200];
    int dim;
    readback *r;
} rb_job;

/* Runs the read-back script once over all jobs (one interpreter start)
 * and parses each file's report; a file that fails to read fails the test. */
static void read_back_all(rb_job *jobs, int n)
{
    require_tools();
    size_t len = 8192 + (size_t)n * 4300;
    char *cmd = malloc(len), out[4300];
    assert_non_null(cmd);
    snprintf(out, sizeof out, "%s.readback.txt", jobs[0].path);
    int k = snprintf(cmd, len, "/usr/bin/python3 '%s'", script_path());
    for (int i = 0; i < n; i++)
        k += snprintf(cmd + k, len - (size_t)k, " %s '%s' %d", jobs[i].fmt, jobs[i].path, jobs[i].dim);
    snprintf(cmd + k, len - (size_t)k, " > '%s' 2>&1", out);
    int rc = test_run(cmd);
    free(cmd);
    FILE *f = fopen(out, "r");
    if (!f)
        fail_msg("%s: the read-back left no report", out);
    for (int i = 0; i < n; i++) {
        jobs[i].r = calloc(1, sizeof *jobs[i].r);
        assert_non_null(jobs[i].r);
    }
    int cur = -1, ended = 0;
    char line[4096];
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "file ", 5) == 0) {
            cur++;
            if (cur >= n)
                fail_msg("%s: more reports than files", out);
            continue;
        }
        if (cur < 0)
            fail_msg("reading back failed before the first file (exit %d): %s", rc, line);
        if (strncmp(line, "error ", 6) == 0)
            fail_msg("%s: reading it back as %s failed: %s", jobs[cur].path, jobs[cur].fmt, line + 6);
        if (strncmp(line, "end ", 4) == 0) {
            ended++;
            continue;
        }
        parse_line(jobs[cur].r, line);
    }
    fclose(f);
    if (rc != 0 || ended != n)
        fail_msg("reading back %d files ended early (exit %d, %d reports; see %s)", n, rc, ended, out);
}

static void free_jobs(rb_job *jobs, int n)
{
    for (int i = 0; i < n; i++)
        free(jobs[i].r);
}

/* Gmsh loads path and saves it as MSH 2.2 into out (out_size bytes). */
static void gmsh_convert(const char *path, char *out, size_t out_size)
{
    require_tools();
    char log[4300], cmd[13000];
    snprintf(out, out_size, "%s.gmsh.msh", path);
    snprintf(log, sizeof log, "%s.gmsh.log", path);
    remove(out);
    snprintf(cmd, sizeof cmd, "gmsh '%s' -save -format msh22 -o '%s' > '%s' 2>&1", path, out, log);
    int rc = test_run(cmd);
    /* Gmsh reports problems it recovers from as errors in its log and
     * still saves what it has: both are failures here. */
    char grep[4400];
    snprintf(grep, sizeof grep, "grep -q '^Error' '%s'", log);
    if (rc != 0 || test_file_size(out) <= 0 || test_run(grep) == 0) {
        char text[4096] = "";
        FILE *f = fopen(log, "r");
        if (f) {
            size_t n = fread(text, 1, sizeof text - 1, f);
            text[n] = 0;
            fclose(f);
        }
        fail_msg("gmsh could not load %s (exit %d):\n%s", path, rc, text);
    }
}

/* ---- the meshes --------------------------------------------------------- */

typedef struct mesh_case {
    cog_labelgrid *grid;
    cog_geometry *geo;
    cog_mesh *mesh;
} mesh_case;

/* shift: added to every label (a negative label); keep: mesh the
 * background too, so that the domain boundary is an interface. */
static void mesh_it(mesh_case *mc, const char *shape, int n, int nz, int32_t shift, int keep)
{
    memset(mc, 0, sizeof *mc);
    cog_synth_params p;
    cog_synth_params_init(&p);
    snprintf(p.shape, sizeof p.shape, "%s", shape);
    p.n[0] = n;
    p.n[1] = nz == 1 ? n / 2 : n;
    p.n[2] = nz;
    cog_context ctx;
    cog_context_init(&ctx);
    if (cog_synth_generate(&ctx, &p, &mc->grid, NULL) != COG_OK)
        fail_msg("%s: %s", shape, ctx.message);
    if (shift) {
        size_t nv = cog_labelgrid_voxels(mc->grid);
        for (size_t i = 0; i < nv; i++)
            cog_labelgrid_set(NULL, mc->grid, i, cog_labelgrid_get(mc->grid, i) + shift);
        if (cog_labelgrid_analyze(&ctx, mc->grid) != COG_OK)
            fail_msg("%s: %s", shape, ctx.message);
    }
    if (cog_voxel_geometry_create(&ctx, mc->grid, &mc->geo) != COG_OK)
        fail_msg("%s: %s", shape, ctx.message);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = mc->grid->spacing[d];
    o.face_table = mc->grid;
    int32_t bg = shift;
    o.nbackground = 1;
    o.background = &bg;
    o.keep_background = keep;
    cog_status st = cog_mesh_generate(&ctx, mc->geo, &o, &mc->mesh);
    if (st != COG_OK)
        fail_msg("%s: %s: %s", shape, cog_status_string(st), ctx.message);
    assert_int_equal(mesh_count_inverted(mc->mesh), 0);
}

static void release(mesh_case *mc)
{
    cog_mesh_free(mc->mesh);
    cog_geometry_free(mc->geo);
    cog_labelgrid_free(mc->grid);
}

/* ---- what the mesh says ------------------------------------------------- */

typedef struct expect {
    int32_t nid;
    int64_t *lcount;       /* [nlabel] */
    double *lsum, *labs;   /* signed volume, abs */
    int64_t *fcount;       /* [nid] facets per face id */
    double *fsum, *fabs;   /* flux */
    int32_t *finside, *fbeyond; /* labels of each face id (consistent over its facets) */
    int32_t nused;         /* face ids with facets */
    cog_index nsurface_vertices;
} expect;

static double flux(const cog_mesh *m, const cog_index *v)
{
    const double *a = m->xyz + 3 * (size_t)v[0], *b = m->xyz + 3 * (size_t)v[1];
    if (m->dim == 2)
        return (a[0] * b[1] - b[0] * a[1]) / 2;
    const double *c = m->xyz + 3 * (size_t)v[2];
    double x[3] = {b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]};
    return (a[0] * x[0] + a[1] * x[1] + a[2] * x[2]) / 6;
}

static double cell_volume(const cog_mesh *m, const cog_index *v)
{
    const double *a = m->xyz + 3 * (size_t)v[0], *b = m->xyz + 3 * (size_t)v[1], *c = m->xyz + 3 * (size_t)v[2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    if (m->dim == 2)
        return (u[0] * w[1] - u[1] * w[0]) / 2;
    const double *d = m->xyz + 3 * (size_t)v[3];
    double x[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    return (x[0] * (d[0] - a[0]) + x[1] * (d[1] - a[1]) + x[2] * (d[2] - a[2])) / 6;
}

static expect expect_of(const cog_mesh *m)
{
    expect e;
    memset(&e, 0, sizeof e);
    e.nid = m->nface + m->nlabel;
    e.lcount = calloc((size_t)m->nlabel, sizeof *e.lcount);
    e.lsum = calloc((size_t)m->nlabel, sizeof *e.lsum);
    e.labs = calloc((size_t)m->nlabel, sizeof *e.labs);
    e.fcount = calloc((size_t)e.nid, sizeof *e.fcount);
    e.fsum = calloc((size_t)e.nid, sizeof *e.fsum);
    e.fabs = calloc((size_t)e.nid, sizeof *e.fabs);
    e.finside = calloc((size_t)e.nid, sizeof *e.finside);
    e.fbeyond = calloc((size_t)e.nid, sizeof *e.fbeyond);
    char *used = calloc((size_t)m->nvertex + 1, 1);
    assert_true(e.lcount && e.lsum && e.labs && e.fcount && e.fsum && e.fabs && e.finside && e.fbeyond && used);
    int K = m->dim + 1, F = m->dim;
    for (cog_index c = 0; c < m->ncell; c++) {
        int32_t i = cog_mesh_label_index(m, m->cell_label[c]);
        assert_true(i >= 0);
        double v = cell_volume(m, m->cells + (size_t)K * c);
        e.lcount[i]++;
        e.lsum[i] += v;
        e.labs[i] += fabs(v);
    }
    for (cog_index f = 0; f < m->nfacet; f++) {
        int32_t id = m->facet_face[f];
        double s = flux(m, m->facets + (size_t)F * f);
        if (e.fcount[id] == 0) {
            e.finside[id] = m->facet_labels[2 * f];
            e.fbeyond[id] = m->facet_labels[2 * f + 1];
            e.nused++;
        } else {
            /* One face id, one inside label: the orientation of a face is that of all its facets. */
            assert_int_equal(e.finside[id], m->facet_labels[2 * f]);
            assert_int_equal(e.fbeyond[id], m->facet_labels[2 * f + 1]);
        }
        e.fcount[id]++;
        e.fsum[id] += s;
        e.fabs[id] += fabs(s);
        for (int k = 0; k < F; k++)
            used[m->facets[(size_t)F * f + k]] = 1;
    }
    for (cog_index v = 0; v < m->nvertex; v++)
        e.nsurface_vertices += used[v];
    free(used);
    return e;
}

static void expect_free(expect *e)
{
    free(e->lcount);
    free(e->lsum);
    free(e->labs);
    free(e->fcount);
    free(e->fsum);
    free(e->fabs);
    free(e->finside);
    free(e->fbeyond);
}

static const rb_group *find_group(const readback *r, const char *kind, const char *key)
{
    for (int i = 0; i < r->ngroup; i++)
        if (strcmp(r->g[i].kind, kind) == 0 && strcmp(r->g[i].key, key) == 0)
            return &r->g[i];
    return NULL;
}

static int count_groups(const readback *r, const char *kind)
{
    int n = 0;
    for (int i = 0; i < r->ngroup; i++)
        n += strcmp(r->g[i].kind, kind) == 0;
    return n;
}

static long long block_count(const readback *r, const char *type)
{
    long long n = 0;
    for (int i = 0; i < r->nblock; i++)
        if (strcmp(r->btype[i], type) == 0)
            n += r->bcount[i];
    return n;
}

static void check_sum(const char *what, const char *key, double got, double want, double abs)
{
    double tol = 1e-9 * fmax(abs, 1e-300);
    if (!(fabs(got - want) <= tol))
        fail_msg("%s %s: measure %.17g read back, %.17g in the mesh (difference %.3g, tolerance %.3g)", what, key,
                 got, want, fabs(got - want), tol);
}

/* Key of label index i / face id f in a format. */
typedef void (*key_fn)(const cog_mesh *m, int32_t i, char *out, size_t n);

static void check_cells(const char *what, const readback *r, const cog_mesh *m, const expect *e, key_fn key)
{
    int present = 0;
    for (int32_t i = 0; i < m->nlabel; i++) {
        if (!e->lcount[i])
            continue;
        present++;
        char k[96];
        key(m, i, k, sizeof k);
        const rb_group *g = find_group(r, "cell", k);
        if (!g)
            fail_msg("%s: no cells of label %d (key %s) read back", what, (int)m->label_value[i], k);
        if (g->count != e->lcount[i])
            fail_msg("%s: label %d: %lld cells read back, %lld in the mesh", what, (int)m->label_value[i],
                     g->count, (long long)e->lcount[i]);
        check_sum(what, k, g->sum, e->lsum[i], e->labs[i]);
        /* The volume from the read-back coordinates is the mesher's own. */
        check_sum(what, k, g->sum, m->label_volume[i], e->labs[i]);
    }
    assert_int_equal(count_groups(r, "cell"), present);
}

/* Facet groups per face id, and the volume enclosed by each label's
 * surface from the read-back fluxes. */
static void check_facets(const char *what, const readback *r, const cog_mesh *m, const expect *e, key_fn key)
{
    double *vol = calloc((size_t)m->nlabel, sizeof *vol);
    assert_non_null(vol);
    for (int32_t id = 0; id < e->nid; id++) {
        if (!e->fcount[id])
            continue;
        char k[96];
        key(m, id, k, sizeof k);
        const rb_group *g = find_group(r, "facet", k);
        if (!g)
            fail_msg("%s: no facets of face id %d (key %s) read back", what, (int)id, k);
        if (g->count != e->fcount[id])
            fail_msg("%s: face id %d: %lld facets read back, %lld in the mesh", what, (int)id, g->count,
                     (long long)e->fcount[id]);
        check_sum(what, k, g->sum, e->fsum[id], e->fabs[id]);
        int32_t a = cog_mesh_label_index(m, e->finside[id]);
        int32_t b = e->fbeyond[id] == COG_LABEL_OUTSIDE ? -1 : cog_mesh_label_index(m, e->fbeyond[id]);
        vol[a] += g->sum;
        if (b >= 0)
            vol[b] -= g->sum;
    }
    assert_int_equal(count_groups(r, "facet"), e->nused);
    for (int32_t i = 0; i < m->nlabel; i++) {
        double tol = 1e-9 * e->labs[i] + 1e-12 * fabs(m->label_volume[i]);
        if (!(fabs(vol[i] - m->label_volume[i]) <= fmax(tol, 1e-9 * fabs(m->label_volume[i]))))
            fail_msg("%s: label %d: its surface read back encloses %.17g, its cells %.17g", what,
                     (int)m->label_value[i], vol[i], m->label_volume[i]);
    }
    free(vol);
}

static void key_label_value(const cog_mesh *m, int32_t i, char *out, size_t n)
{
    snprintf(out, n, "%d", (int)m->label_value[i]);
}

static void key_face_id(const cog_mesh *m, int32_t f, char *out, size_t n)
{
    (void)m;
    snprintf(out, n, "%d", (int)f);
}

static void key_face_id1(const cog_mesh *m, int32_t f, char *out, size_t n)
{
    (void)m;
    snprintf(out, n, "%d", (int)f + 1);
}

/* Gmsh physical tag of label index i (the mapping of cog_write_msh). */
static int msh_label_tag(const cog_mesh *m, int32_t i)
{
    int positive = 1;
    for (int32_t j = 0; j < m->nlabel; j++)
        positive &= m->label_value[j] > 0;
    return positive ? m->label_value[i] : i + 1;
}

static void key_msh_label(const cog_mesh *m, int32_t i, char *out, size_t n)
{
    snprintf(out, n, "%d", msh_label_tag(m, i));
}

static void key_abaqus_label(const cog_mesh *m, int32_t i, char *out, size_t n)
{
    cog_label_name(m->label_value[i], 1, out, n);
}

static void key_abaqus_face(const cog_mesh *m, int32_t f, char *out, size_t n)
{
    cog_face_name(m, f, 1, out, n);
}

static void key_face_name(const cog_mesh *m, int32_t f, char *out, size_t n)
{
    cog_face_name(m, f, 0, out, n);
}

static void key_svg_label(const cog_mesh *m, int32_t i, char *out, size_t n)
{
    cog_label_name(m->label_value[i], 0, out, n);
}

/* OBJ groups are numbered in file order: the k-th face id with facets. */
static const expect *obj_expect;
static void key_obj_group(const cog_mesh *m, int32_t f, char *out, size_t n)
{
    (void)m;
    int k = 0;
    for (int32_t id = 0; id < f; id++)
        k += obj_expect->fcount[id] > 0;
    snprintf(out, n, "%d", k);
}

static void check_pairs(const char *what, const readback *r, const cog_mesh *m, const expect *e)
{
    assert_int_equal(r->npair, e->nused);
    for (int i = 0; i < r->npair; i++) {
        int id = r->pair[i][0];
        if (id < 0 || id >= e->nid || !e->fcount[id])
            fail_msg("%s: a facet read back has face id %d, which the mesh does not use", what, id);
        if (r->pair[i][1] != e->finside[id] || r->pair[i][2] != e->fbeyond[id])
            fail_msg("%s: face id %d read back with labels %d | %d, the mesh has %d | %d", what, id,
                     r->pair[i][1], r->pair[i][2], (int)e->finside[id], (int)e->fbeyond[id]);
    }
    (void)m;
}

static void check_counts(const char *what, const readback *r, const cog_mesh *m, long long points)
{
    if (r->points != points)
        fail_msg("%s: %lld points read back, %lld expected", what, r->points, points);
    const char *ct = m->dim == 3 ? "tetra" : "triangle", *ft = m->dim == 3 ? "triangle" : "line";
    if (block_count(r, ct) != m->ncell)
        fail_msg("%s: %lld %s read back, %lld in the mesh", what, block_count(r, ct), ct, (long long)m->ncell);
    if (block_count(r, ft) != m->nfacet)
        fail_msg("%s: %lld %s read back, %lld facets in the mesh", what, block_count(r, ft), ft,
                 (long long)m->nfacet);
}

/* ---- one mesh through every format --------------------------------------- */

static void write_ok(const char *path, const cog_mesh *m, const char *format)
{
    cog_context ctx;
    cog_context_init(&ctx);
    remove(path);
    cog_status st = cog_write_mesh(&ctx, path, m, format);
    if (st != COG_OK)
        fail_msg("%s: %s: %s", path, cog_status_string(st), ctx.message);
    assert_true(test_file_size(path) > 0);
}

/* The physical names of a Gmsh file: one per group, with its tag and
 * dimension as cog_write_msh documents. */
static void check_msh_names(const char *what, const readback *r, const cog_mesh *m, const expect *e)
{
    assert_int_equal(r->nname, count_groups(r, "cell") + count_groups(r, "facet"));
    for (int i = 0; i < r->nname; i++) {
        char want[96];
        int found = 0;
        for (int32_t j = 0; j < m->nlabel && !found; j++) {
            cog_label_name(m->label_value[j], 0, want, sizeof want);
            if (strcmp(want, r->name[i]) == 0) {
                assert_int_equal(r->name_tag[i], msh_label_tag(m, j));
                assert_int_equal(r->name_dim[i], m->dim);
                found = 1;
            }
        }
        for (int32_t f = 0; f < e->nid && !found; f++) {
            cog_face_name(m, f, 0, want, sizeof want);
            if (strcmp(want, r->name[i]) == 0) {
                assert_int_equal(r->name_tag[i], f + 1);
                assert_int_equal(r->name_dim[i], m->dim - 1);
                found = 1;
            }
        }
        if (!found)
            fail_msg("%s: physical name %s names no label or face", what, r->name[i]);
    }
}

/* VTK's own reader sees exactly the mesh: every coordinate bit for bit,
 * the cells then the facets with their VTK types and vertices, every
 * value of the four cell arrays and the face table. */
static void check_vtk_exact(const char *path, const cog_mesh *m)
{
    test_vtk_grid g;
    char err[512];
    if (test_vtk_read(path, &g, err, sizeof err) != 0)
        fail_msg("%s", err);
    assert_int_equal(g.npoint, m->nvertex);
    assert_int_equal(g.ncell, (long long)m->ncell + m->nfacet);
    for (long long i = 0; i < 3 * g.npoint; i++)
        if (g.xyz[i] != m->xyz[i])
            fail_msg("%s: coordinate %lld is %.17g, the mesh has %.17g", path, i, g.xyz[i], m->xyz[i]);
    int K = m->dim + 1, F = m->dim;
    int cell_type = m->dim == 3 ? 10 : 5, facet_type = m->dim == 3 ? 5 : 3; /* VTK_TETRA, _TRIANGLE, _LINE */
    if (!g.label || !g.label_beyond || !g.face || !g.dimension || g.nface_table != m->nface)
        fail_msg("%s: a cell array or the face table is missing", path);
    for (long long c = 0; c < g.ncell; c++) {
        int is_cell = c < m->ncell;
        long long f = c - m->ncell;
        int n = is_cell ? K : F;
        const cog_index *v = is_cell ? m->cells + (size_t)K * (size_t)c : m->facets + (size_t)F * (size_t)f;
        if (g.type[c] != (is_cell ? cell_type : facet_type) || g.offset[c + 1] - g.offset[c] != n)
            fail_msg("%s: cell %lld has type %d with %lld points", path, c, g.type[c], g.offset[c + 1] - g.offset[c]);
        for (int k = 0; k < n; k++)
            if (g.conn[g.offset[c] + k] != v[k])
                fail_msg("%s: cell %lld point %d is %lld, the mesh has %lld", path, c, k, g.conn[g.offset[c] + k],
                         (long long)v[k]);
        int label = is_cell ? m->cell_label[c] : m->facet_labels[2 * f];
        int beyond = is_cell ? m->cell_label[c] : m->facet_labels[2 * f + 1];
        int face = is_cell ? -1 : m->facet_face[f];
        if (g.label[c] != label || g.label_beyond[c] != beyond || g.face[c] != face ||
            g.dimension[c] != (is_cell ? m->dim : m->dim - 1))
            fail_msg("%s: cell %lld has arrays %d %d %d %d, the mesh %d %d %d %d", path, c, g.label[c],
                     g.label_beyond[c], g.face[c], g.dimension[c], label, beyond, face, is_cell ? m->dim : m->dim - 1);
    }
    for (int i = 0; i < 2 * m->nface; i++)
        assert_int_equal(g.face_table[i], m->face_label[i]);
    test_vtk_grid_free(&g);
}

enum {
    J_VTU, J_VTK, J_MSH4, J_MSH4_GMSH, J_MSH2, J_MSH2_GMSH, J_MESH, J_MESH_GMSH, J_INP, J_STL, J_PLY, J_OBJ,
    J_COUNT
};

/* Writes m in every format it can hold, lets Gmsh load the .msh and .mesh
 * files and save them again, reads everything back in one go and compares. */
static void check_all_formats(const char *tag, const cog_mesh *m)
{
    expect e = expect_of(m);
    static const struct {
        const char *fmt, *write, *suffix;
    } spec[J_COUNT] = {
        {"vtu", NULL, ".vtu"},          {"vtk", NULL, ".vtk"},        {"msh", "msh4", "_msh4.msh"},
        {"msh", NULL, NULL},            {"msh", "msh2", "_msh2.msh"}, {"msh", NULL, NULL},
        {"mesh", NULL, ".mesh"},        {"mshgeo", NULL, NULL},       {"inp", NULL, ".inp"},
        {"stl", NULL, ".stl"},          {"ply", NULL, ".ply"},        {"obj", NULL, ".obj"},
    };
    rb_job jobs[J_COUNT];
    int n = m->dim == 3 ? J_COUNT : J_STL;
    for (int j = 0; j < n; j++) {
        jobs[j].fmt = spec[j].fmt;
        jobs[j].dim = m->dim;
        jobs[j].r = NULL;
        if (spec[j].suffix) {
            char name[128];
            snprintf(name, sizeof name, "%s%s", tag, spec[j].suffix);
            test_scratch_path(name, jobs[j].path, sizeof jobs[j].path);
            write_ok(jobs[j].path, m, spec[j].write);
        } else {
            /* Gmsh's copy of the file before it. */
            gmsh_convert(jobs[j - 1].path, jobs[j].path, sizeof jobs[j].path);
        }
    }
    read_back_all(jobs, n);
    char what[4400];
    for (int j = 0; j < n; j++) {
        const readback *r = jobs[j].r;
        snprintf(what, sizeof what, "%s%s", jobs[j].path, spec[j].suffix ? "" : " (saved by gmsh)");
        switch (j) {
        case J_VTU:
        case J_VTK:
            check_vtk_exact(jobs[j].path, m);
            check_counts(what, r, m, m->nvertex);
            check_cells(what, r, m, &e, key_label_value);
            check_facets(what, r, m, &e, key_face_id);
            check_pairs(what, r, m, &e);
            assert_int_equal(r->ndimension, 2);
            for (int i = 0; i < 2; i++)
                assert_int_equal(r->dim_value[i], strcmp(r->dim_kind[i], "cell") == 0 ? m->dim : m->dim - 1);
            break;
        case J_MSH4:
        case J_MSH4_GMSH:
        case J_MSH2:
        case J_MSH2_GMSH:
            /* Gmsh saves only the nodes its elements use: all of them. */
            check_counts(what, r, m, m->nvertex);
            check_cells(what, r, m, &e, key_msh_label);
            check_facets(what, r, m, &e, key_face_id1);
            check_msh_names(what, r, m, &e);
            break;
        case J_MESH:
            check_counts(what, r, m, m->nvertex);
            check_cells(what, r, m, &e, key_label_value);
            check_facets(what, r, m, &e, key_face_id1);
            break;
        case J_MESH_GMSH:
            /* Gmsh makes each Medit reference an elementary entity. */
            check_counts(what, r, m, m->nvertex);
            check_cells(what, r, m, &e, key_label_value);
            check_facets(what, r, m, &e, key_face_id1);
            break;
        case J_INP:
            /* Abaqus keeps the facets as surfaces on the cells, not as elements. */
            if (r->points != m->nvertex || block_count(r, m->dim == 3 ? "tetra" : "triangle") != m->ncell)
                fail_msg("%s: %lld points and %lld cells read back, %lld and %lld in the mesh", what, r->points,
                         block_count(r, m->dim == 3 ? "tetra" : "triangle"), (long long)m->nvertex,
                         (long long)m->ncell);
            assert_int_equal(r->nblock, 1);
            check_cells(what, r, m, &e, key_abaqus_label);
            check_facets(what, r, m, &e, key_abaqus_face);
            break;
        case J_STL:
            /* meshio merges equal coordinates: the vertices the facets use. */
            if (r->points != e.nsurface_vertices || block_count(r, "triangle") != m->nfacet)
                fail_msg("%s: %lld points, %lld triangles read back; %lld and %lld in the mesh", what, r->points,
                         block_count(r, "triangle"), (long long)e.nsurface_vertices, (long long)m->nfacet);
            assert_int_equal(r->badnormals, 0);
            check_facets(what, r, m, &e, key_face_name);
            break;
        case J_PLY:
            assert_int_equal(r->points, e.nsurface_vertices);
            assert_int_equal(block_count(r, "triangle"), m->nfacet);
            check_facets(what, r, m, &e, key_face_id);
            check_pairs(what, r, m, &e);
            break;
        case J_OBJ:
            assert_int_equal(r->points, e.nsurface_vertices);
            assert_int_equal(block_count(r, "triangle"), m->nfacet);
            obj_expect = &e;
            check_facets(what, r, m, &e, key_obj_group);
            break;
        default:
            break;
        }
    }
    free_jobs(jobs, n);
    expect_free(&e);
}

/* Face kinds a case must contain so that every kind is exercised. */
static void check_face_kinds(const cog_mesh *m, int want_unmeshed, int want_box, int want_pair)
{
    int unmeshed = 0, box = 0, pair = 0;
    for (cog_index f = 0; f < m->nfacet; f++) {
        int32_t b = m->facet_labels[2 * f + 1];
        if (b == COG_LABEL_OUTSIDE)
            box = 1;
        else if (cog_mesh_label_index(m, b) < 0)
            unmeshed = 1;
        else
            pair = 1;
    }
    assert_int_equal(unmeshed, want_unmeshed);
    assert_int_equal(box, want_box);
    assert_int_equal(pair, want_pair);
}

static void test_touching_all_formats(void **state)
{
    (void)state;
    mesh_case mc;
    mesh_it(&mc, "touching", 28, 28, 0, 0);
    check_face_kinds(mc.mesh, 1, 0, 1);
    check_all_formats("touching", mc.mesh);
    release(&mc);
}

static void test_shells_negative_all_formats(void **state)
{
    (void)state;
    mesh_case mc;
    /* Labels -1 (kept background, on the box), 0, 1, 2: Gmsh tags by index. */
    mesh_it(&mc, "shells", 24, 24, -1, 1);
    assert_int_equal(mc.mesh->label_value[0], -1);
    check_face_kinds(mc.mesh, 0, 1, 1);
    check_all_formats("shells", mc.mesh);
    release(&mc);
}

static void test_profile_2d_formats(void **state)
{
    (void)state;
    mesh_case mc;
    mesh_it(&mc, "profile", 64, 1, 0, 0);
    assert_int_equal(mc.mesh->dim, 2);
    check_face_kinds(mc.mesh, 0, 1, 1);
    check_all_formats("profile", mc.mesh);

    /* SVG: per label the filled triangles with the mesh's signed area
     * (positive: y is drawn as it is, downward like image rows), per face
     * id the segments with the mesh's flux. */
    expect e = expect_of(mc.mesh);
    rb_job svg[2] = {{"svg", "", 2, NULL}, {"svg", "", 2, NULL}};
    test_scratch_path("profile.svg", svg[0].path, sizeof svg[0].path);
    write_ok(svg[0].path, mc.mesh, NULL);
    /* With a palette the labels get its colours; cell edges drawn. */
    cog_palette_entry entry[2] = {{{0x12, 0x34, 0x56}, mc.mesh->label_value[0], ""},
                                  {{0xfe, 0xdc, 0xba}, mc.mesh->label_value[1], ""}};
    cog_palette pal = {2, entry};
    cog_mesh_write_options o = {.palette = &pal, .svg_cell_edges = 1};
    cog_context ctx;
    cog_context_init(&ctx);
    test_scratch_path("profile_palette.svg", svg[1].path, sizeof svg[1].path);
    assert_int_equal(cog_write_mesh_opt(&ctx, svg[1].path, mc.mesh, NULL, &o), COG_OK);
    read_back_all(svg, 2);
    readback *r = svg[0].r;
    check_cells("profile.svg", r, mc.mesh, &e, key_svg_label);
    check_facets("profile.svg", r, mc.mesh, &e, key_face_name);
    for (int i = 0; i < r->nfill; i++) {
        int found = 0;
        for (int32_t j = 0; j < mc.mesh->nlabel; j++) {
            char k[96];
            cog_label_name(mc.mesh->label_value[j], 0, k, sizeof k);
            if (strcmp(k, r->fill_key[i]) == 0) {
                assert_int_equal(r->fill[i], cog_label_colour(mc.mesh->label_value[j]));
                found = 1;
            }
        }
        assert_true(found);
    }
    assert_int_equal(r->nfill, mc.mesh->nlabel);

    r = svg[1].r;
    check_cells("profile_palette.svg", r, mc.mesh, &e, key_svg_label);
    int seen = 0;
    for (int i = 0; i < r->nfill; i++) {
        char k0[96], k1[96];
        cog_label_name(mc.mesh->label_value[0], 0, k0, sizeof k0);
        cog_label_name(mc.mesh->label_value[1], 0, k1, sizeof k1);
        if (strcmp(r->fill_key[i], k0) == 0) {
            assert_int_equal(r->fill[i], 0x123456);
            seen++;
        } else if (strcmp(r->fill_key[i], k1) == 0) {
            assert_int_equal(r->fill[i], 0xfedcba);
            seen++;
        }
    }
    assert_int_equal(seen, 2);
    free_jobs(svg, 2);

    /* Surfaces of a 2D mesh: a clear error, no file. */
    char path[4096];
    static const char *surf[] = {"x.stl", "x.ply", "x.obj"};
    for (int k = 0; k < 3; k++) {
        test_scratch_path(surf[k], path, sizeof path);
        remove(path);
        assert_int_equal(cog_write_mesh(&ctx, path, mc.mesh, NULL), COG_ERR_ARG);
        assert_non_null(strstr(ctx.message, "2D"));
        assert_int_equal(test_file_size(path), -1);
    }
    expect_free(&e);
    release(&mc);
}

/* ---- errors and the file discipline ------------------------------------- */

static mesh_case small3;

static void small_mesh(void)
{
    if (!small3.mesh)
        mesh_it(&small3, "touching", 16, 16, 0, 0);
}

/* No "*.part*" file left in the scratch folder. */
static void assert_no_partial(void)
{
    DIR *d = opendir(test_scratch_dir());
    assert_non_null(d);
    struct dirent *de;
    while ((de = readdir(d)))
        if (strstr(de->d_name, ".part"))
            fail_msg("a temporary file was left behind: %s", de->d_name);
    closedir(d);
}

static void test_format_choice(void **state)
{
    (void)state;
    small_mesh();
    cog_context ctx;
    cog_context_init(&ctx);
    char path[4096];
    assert_string_equal(cog_mesh_format_of_path("a/b.MSH"), "msh4");
    assert_string_equal(cog_mesh_format_of_path("b.mesh"), "mesh");
    assert_string_equal(cog_mesh_format_of_path("b.Vtk"), "vtk");
    assert_null(cog_mesh_format_of_path("b.msh.gz"));
    assert_null(cog_mesh_format_of_path("dir.vtu/file"));

    test_scratch_path("m.xyz", path, sizeof path);
    assert_int_equal(cog_write_mesh(&ctx, path, small3.mesh, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, ".xyz"));
    assert_non_null(strstr(ctx.message, ".msh"));
    assert_non_null(strstr(ctx.message, ".inp"));
    assert_int_equal(test_file_size(path), -1);

    test_scratch_path("noext", path, sizeof path);
    assert_int_equal(cog_write_mesh(&ctx, path, small3.mesh, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "extension"));

    assert_int_equal(cog_write_mesh(&ctx, path, small3.mesh, "fem"), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "\"fem\""));
    assert_int_equal(test_file_size(path), -1);

    test_scratch_path("m3d.svg", path, sizeof path);
    assert_int_equal(cog_write_mesh(&ctx, path, small3.mesh, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "3D"));
    assert_int_equal(test_file_size(path), -1);

    /* The format overrides the extension: a 2.2 file named .txt. */
    test_scratch_path("m.txt", path, sizeof path);
    assert_int_equal(cog_write_mesh(&ctx, path, small3.mesh, "MSH2"), COG_OK);
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char line[64] = "";
    assert_non_null(fgets(line, sizeof line, f));
    assert_non_null(fgets(line, sizeof line, f));
    fclose(f);
    assert_string_equal(line, "2.2 0 8\n");
    assert_int_equal(cog_write_msh(&ctx, path, small3.mesh, 3), COG_ERR_ARG);
    assert_no_partial();
}

static const char *all_formats[] = {"vtu", "vtk", "msh4", "msh2", "mesh", "inp", "stl", "ply", "obj"};

static void test_missing_folder(void **state)
{
    (void)state;
    small_mesh();
    char dir[4096], path[4200];
    test_scratch_path("no/such/folder", dir, sizeof dir);
    for (size_t k = 0; k < sizeof all_formats / sizeof all_formats[0]; k++) {
        cog_context ctx;
        cog_context_init(&ctx);
        snprintf(path, sizeof path, "%s/m.%s", dir, all_formats[k]);
        assert_int_equal(cog_write_mesh(&ctx, path, small3.mesh, all_formats[k]), COG_ERR_IO);
        /* One sentence naming the file and the cause. */
        if (!strstr(ctx.message, path) || !strstr(ctx.message, "No such file or directory"))
            fail_msg("%s: message \"%s\"", all_formats[k], ctx.message);
        assert_int_equal(test_file_size(path), -1);
    }
}

static void test_device_full(void **state)
{
    (void)state;
    small_mesh();
    static const char *text_formats[] = {"msh4", "msh2", "mesh", "inp", "stl", "ply", "obj"};
    for (size_t k = 0; k < sizeof text_formats / sizeof text_formats[0]; k++) {
        FILE *f = fopen("/dev/full", "wb");
        if (!f)
            fail_msg("/dev/full cannot be opened: %s", strerror(errno));
        cog_context ctx;
        cog_context_init(&ctx);
        cog_status st = cog_write_mesh_stream(&ctx, f, "full.out", small3.mesh, text_formats[k], NULL);
        fclose(f);
        assert_int_equal(st, COG_ERR_IO);
        if (strcmp(ctx.message, "cannot write full.out: No space left on device") != 0)
            fail_msg("%s: message \"%s\"", text_formats[k], ctx.message);
    }
}

/* A file size limit makes every write past it fail (EFBIG): the writers
 * must report it and leave neither the target nor a temporary file. */
static void test_size_limit(void **state)
{
    (void)state;
    small_mesh();
    struct rlimit old, lim;
    assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
    void (*prev)(int) = signal(SIGXFSZ, SIG_IGN);
    char path[4096];
    for (size_t k = 0; k < sizeof all_formats / sizeof all_formats[0]; k++) {
        char name[64];
        snprintf(name, sizeof name, "limited.%s", all_formats[k]);
        test_scratch_path(name, path, sizeof path);
        remove(path);
        cog_context ctx;
        cog_context_init(&ctx);
        lim = old;
        lim.rlim_cur = 2000;
        assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
        cog_status st = cog_write_mesh(&ctx, path, small3.mesh, all_formats[k]);
        assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
        if (st != COG_ERR_IO || !strstr(ctx.message, "cannot write"))
            fail_msg("%s: %s: \"%s\"", name, cog_status_string(st), ctx.message);
        assert_int_equal(test_file_size(path), -1);
        assert_no_partial();
    }
    signal(SIGXFSZ, prev);
}

static void test_deterministic(void **state)
{
    (void)state;
    small_mesh();
    mesh_case again;
    mesh_it(&again, "touching", 16, 16, 0, 0);
    for (size_t k = 0; k < sizeof all_formats / sizeof all_formats[0]; k++) {
        char a[4096], b[4096], name[64], cmd[9000];
        snprintf(name, sizeof name, "det_a.%s", all_formats[k]);
        test_scratch_path(name, a, sizeof a);
        snprintf(name, sizeof name, "det_b.%s", all_formats[k]);
        test_scratch_path(name, b, sizeof b);
        write_ok(a, small3.mesh, all_formats[k]);
        write_ok(b, again.mesh, all_formats[k]);
        snprintf(cmd, sizeof cmd, "cmp -s '%s' '%s'", a, b);
        if (test_run(cmd) != 0)
            fail_msg("%s: two writes of the same mesh differ", all_formats[k]);
    }
    /* Overwriting an existing file replaces it whole. */
    char path[4096];
    test_scratch_path("det_a.obj", path, sizeof path);
    long long before = test_file_size(path);
    write_ok(path, small3.mesh, "obj");
    assert_int_equal(test_file_size(path), before);
    release(&again);
    assert_no_partial();
}

/* A crashed earlier run may have left temporary files in the persistent
 * scratch folder; start from none so that assert_no_partial judges this run. */
static int setup(void **state)
{
    (void)state;
    DIR *d = opendir(test_scratch_dir());
    if (!d)
        return -1;
    struct dirent *de;
    char path[8192];
    while ((de = readdir(d)))
        if (strstr(de->d_name, ".part")) {
            snprintf(path, sizeof path, "%s/%s", test_scratch_dir(), de->d_name);
            remove(path);
        }
    closedir(d);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    if (small3.mesh)
        release(&small3);
    memset(&small3, 0, sizeof small3);
    return 0;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_touching_all_formats),
        cmocka_unit_test(test_shells_negative_all_formats),
        cmocka_unit_test(test_profile_2d_formats),
        cmocka_unit_test(test_format_choice),
        cmocka_unit_test(test_missing_folder),
        cmocka_unit_test(test_device_full),
        cmocka_unit_test(test_size_limit),
        cmocka_unit_test(test_deterministic),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
