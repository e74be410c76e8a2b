/* Mesh helpers on the C side: derived properties, grain libraries, affine maps, voxelization. */
#include "geom_internal.h"
#include "uhpc/core.h"

#include <dirent.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>

void uhpc_mesh_finish(uhpc_mesh *m)
{
    /* volume centroid from the signed tetrahedra (origin, triangle): sum V_t (a + b + c) / 4 */
    double c[3] = {0, 0, 0}, vol = 0;
    for (int k = 0; k < 3; k++) {
        m->lo[k] = INFINITY;
        m->hi[k] = -INFINITY;
    }
    for (size_t i = 0; i < m->nv; i++)
        for (int k = 0; k < 3; k++) {
            double x = m->v[3 * i + k];
            m->lo[k] = x < m->lo[k] ? x : m->lo[k];
            m->hi[k] = x > m->hi[k] ? x : m->hi[k];
        }
    for (size_t t = 0; t < m->nf; t++) {
        const double *a = m->v + 3 * m->f[3 * t], *b = m->v + 3 * m->f[3 * t + 1],
                     *d = m->v + 3 * m->f[3 * t + 2];
        double v6 = a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0]) +
                    a[2] * (b[0] * d[1] - b[1] * d[0]);
        vol += v6;
        for (int k = 0; k < 3; k++)
            c[k] += v6 * (a[k] + b[k] + d[k]);
    }
    for (int k = 0; k < 3; k++)
        m->centroid[k] = vol != 0 ? c[k] / (4.0 * vol) : 0.5 * (m->lo[k] + m->hi[k]);
    m->eq_diameter = cbrt(6.0 * m->volume / M_PI);
}

int uhpc_mesh_units_parse(const char *text, double *unit)
{
    if (!strcmp(text, "m"))
        *unit = 1.0;
    else if (!strcmp(text, "mm"))
        *unit = 1e-3;
    else if (!strcmp(text, "um"))
        *unit = 1e-6;
    else
        return uhpc_error_set(UHPC_EINVAL, "mesh units \"%s\": expected m, mm or um", text);
    return 0;
}

static int mesh_ext(const char *name)
{
    const char *dot = strrchr(name, '.');
    if (!dot)
        return 0;
    const char *ok[] = {".stl", ".STL", ".off", ".OFF", ".ply", ".PLY", ".obj", ".OBJ"};
    for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++)
        if (!strcmp(dot, ok[i]))
            return 1;
    return 0;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

int uhpc_mesh_library_load(const char *const *paths, size_t npaths, const uhpc_mesh_opts *o,
                           uhpc_mesh **lib, size_t *n)
{
    *lib = NULL;
    *n = 0;
    char **files = NULL;
    size_t nf = 0, cap = 0;
    int rc = -1;
    for (size_t p = 0; p < npaths; p++) {
        struct stat st;
        if (stat(paths[p], &st) != 0) {
            uhpc_error_set(UHPC_ENOTFOUND, "%s: no such file or directory", paths[p]);
            goto done;
        }
        size_t first = nf;
        if (S_ISDIR(st.st_mode)) {
            DIR *d = opendir(paths[p]);
            if (!d) {
                uhpc_error_set(UHPC_EIO, "%s: cannot read directory", paths[p]);
                goto done;
            }
            struct dirent *e;
            while ((e = readdir(d))) {
                if (e->d_name[0] == '.' || !mesh_ext(e->d_name))
                    continue;
                if (nf == cap) {
                    cap = cap ? 2 * cap : 64;
                    char **nfiles = realloc(files, cap * sizeof *files);
                    if (!nfiles) {
                        closedir(d);
                        uhpc_error_set(UHPC_ENOMEM, "out of memory listing %s", paths[p]);
                        goto done;
                    }
                    files = nfiles;
                }
                size_t len = strlen(paths[p]) + strlen(e->d_name) + 2;
                files[nf] = malloc(len);
                if (!files[nf]) {
                    closedir(d);
                    uhpc_error_set(UHPC_ENOMEM, "out of memory listing %s", paths[p]);
                    goto done;
                }
                snprintf(files[nf++], len, "%s/%s", paths[p], e->d_name);
            }
            closedir(d);
            if (nf == first) {
                uhpc_error_set(UHPC_ENOTFOUND,
                               "%s: directory holds no mesh files (.stl, .off, .ply, .obj)",
                               paths[p]);
                goto done;
            }
            /* readdir order is file-system dependent: sort so the same seed picks the same grains
             */
            qsort(files + first, nf - first, sizeof *files, cmp_str);
        } else {
            if (nf == cap) {
                cap = cap ? 2 * cap : 64;
                char **nfiles = realloc(files, cap * sizeof *files);
                if (!nfiles) {
                    uhpc_error_set(UHPC_ENOMEM, "out of memory");
                    goto done;
                }
                files = nfiles;
            }
            files[nf] = strdup(paths[p]);
            if (!files[nf]) {
                uhpc_error_set(UHPC_ENOMEM, "out of memory");
                goto done;
            }
            nf++;
        }
    }
    if (nf == 0) {
        uhpc_error_set(UHPC_EINVAL, "no mesh files given");
        goto done;
    }
    size_t nl = 0, lcap = nf;
    *lib = uhpc_calloc(lcap, sizeof **lib, "mesh library");
    if (!*lib)
        goto done;
    for (size_t i = 0; i < nf; i++) {
        uhpc_mesh *ms;
        size_t k;
        if (uhpc_mesh_load_shells(files[i], o, &ms, &k)) {
            uhpc_mesh_library_free(*lib, nl);
            *lib = NULL;
            goto done;
        }
        if (nl + k > lcap) {
            lcap = 2 * (nl + k);
            uhpc_mesh *l2 = realloc(*lib, lcap * sizeof **lib);
            if (!l2) {
                for (size_t c = 0; c < k; c++)
                    uhpc_mesh_free(&ms[c]);
                free(ms);
                uhpc_mesh_library_free(*lib, nl);
                *lib = NULL;
                uhpc_error_set(UHPC_ENOMEM, "out of memory for the mesh library");
                goto done;
            }
            *lib = l2;
        }
        memcpy(*lib + nl, ms, k * sizeof *ms);
        nl += k;
        free(ms);
    }
    *n = nl;
    rc = 0;
done:
    for (size_t i = 0; i < nf; i++)
        free(files[i]);
    free(files);
    return rc;
}

void uhpc_mesh_library_free(uhpc_mesh *lib, size_t n)
{
    if (!lib)
        return;
    for (size_t i = 0; i < n; i++)
        uhpc_mesh_free(&lib[i]);
    free(lib);
}

void uhpc_affine_apply(const double T[12], const double x[3], double y[3])
{
    for (int r = 0; r < 3; r++)
        y[r] = T[3 * r] * x[0] + T[3 * r + 1] * x[1] + T[3 * r + 2] * x[2] + T[9 + r];
}

int uhpc_affine_invert(const double T[12], double Ti[12])
{
    const double *a = T;
    double det = a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) +
                 a[2] * (a[3] * a[7] - a[4] * a[6]);
    if (det == 0 || !isfinite(det))
        return -1;
    double id = 1.0 / det;
    Ti[0] = (a[4] * a[8] - a[5] * a[7]) * id;
    Ti[1] = (a[2] * a[7] - a[1] * a[8]) * id;
    Ti[2] = (a[1] * a[5] - a[2] * a[4]) * id;
    Ti[3] = (a[5] * a[6] - a[3] * a[8]) * id;
    Ti[4] = (a[0] * a[8] - a[2] * a[6]) * id;
    Ti[5] = (a[2] * a[3] - a[0] * a[5]) * id;
    Ti[6] = (a[3] * a[7] - a[4] * a[6]) * id;
    Ti[7] = (a[1] * a[6] - a[0] * a[7]) * id;
    Ti[8] = (a[0] * a[4] - a[1] * a[3]) * id;
    for (int r = 0; r < 3; r++)
        Ti[9 + r] = -(Ti[3 * r] * T[9] + Ti[3 * r + 1] * T[10] + Ti[3 * r + 2] * T[11]);
    return 0;
}

void uhpc_affine_compose(const double A[12], const double B[12], double AB[12])
{
    double R[12];
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++)
            R[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
        R[9 + r] = A[3 * r] * B[9] + A[3 * r + 1] * B[10] + A[3 * r + 2] * B[11] + A[9 + r];
    }
    memcpy(AB, R, sizeof R);
}

uint64_t uhpc_splitmix64(uint64_t *state)
{
    uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

uint64_t uhpc_stream_seed(uint64_t seed, int stream)
{
    uint64_t s = seed ^ (0x5851f42d4c957f2dULL * (uint64_t)stream);
    uhpc_splitmix64(&s);
    return uhpc_splitmix64(&s);
}

size_t uhpc_par_min(void)
{
    static long cached = -1;
    if (cached < 0) {
        const char *e = getenv("UHPC_PAR_MIN");
        cached = e ? atol(e) : 16384;
        if (cached < 0)
            cached = 0;
    }
    return (size_t)cached;
}

size_t uhpc_peak_rss_kb(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) != 0)
        return 0;
    return (size_t)ru.ru_maxrss;
}

/* ---- voxelization ----
 * Own code rather than CGAL queries because the method needs exact semantics: every z-ray through
 * a column of voxel centres must cross a closed surface an even number of times, also when it
 * hits a shared edge or vertex exactly. Ray/AABB-tree intersection in floating point reports such
 * hits twice or not at all; here each triangle's coverage of the column point uses edge functions
 * evaluated in a canonical vertex order (bit-identical for the two triangles sharing an edge) and
 * a top-left tie rule, so shared edges and vertices are owned by exactly one triangle. The
 * winding number (signed crossings below the voxel centre) then classifies every voxel.
 * The tests check it against CGAL Side_of_triangle_mesh and against analytic volumes. */

typedef struct {
    int64_t col;
    double z;
    int delta;
} crossing;

static int cmp_crossing(const void *a, const void *b)
{
    const crossing *p = a, *q = b;
    if (p->col != q->col)
        return p->col < q->col ? -1 : 1;
    if (p->z != q->z)
        return p->z < q->z ? -1 : 1;
    return (p->delta > q->delta) - (p->delta < q->delta);
}

/* 2D edge function of p against edge (a, b), computed with the lexicographically smaller vertex
 * first so that the value for (b, a) is exactly the negation. */
static double edge_fn(const double *a, const double *b, double px, double py)
{
    int swap = a[0] > b[0] || (a[0] == b[0] && a[1] > b[1]);
    const double *u = swap ? b : a, *w = swap ? a : b;
    double e = (w[0] - u[0]) * (py - u[1]) - (w[1] - u[1]) * (px - u[0]);
    return swap ? -e : e;
}

/* For a counter-clockwise triangle, is the edge a->b a "top-left" edge that owns points on it? */
static int owns_edge(const double *a, const double *b)
{
    double dx = b[0] - a[0], dy = b[1] - a[1];
    return dy < 0 || (dy == 0 && dx > 0);
}

int uhpc_mesh_voxelize(const uhpc_mesh *m, const double T[12], const uhpc_voxel_grid *g,
                       uint8_t *vox, uint8_t value, size_t *count)
{
    if (count)
        *count = 0;
    if (!(g->h > 0) || g->n[0] <= 0 || g->n[1] <= 0 || g->n[2] <= 0)
        return uhpc_error_set(UHPC_EINVAL, "voxel grid %d x %d x %d with edge %g is empty", g->n[0],
                              g->n[1], g->n[2], g->h);
    double *w = malloc(3 * m->nv * sizeof(double));
    size_t cap = 4 * m->nf + 16, nc = 0;
    crossing *cr = malloc(cap * sizeof *cr);
    if (!w || !cr) {
        free(w);
        free(cr);
        return uhpc_error_set(UHPC_ENOMEM, "out of memory voxelizing %s", m->path);
    }
    for (size_t i = 0; i < m->nv; i++) {
        if (T)
            uhpc_affine_apply(T, m->v + 3 * i, w + 3 * i);
        else
            memcpy(w + 3 * i, m->v + 3 * i, 3 * sizeof(double));
    }
    const double h = g->h, ox = g->origin[0], oy = g->origin[1], oz = g->origin[2];
    const int n0 = g->n[0], n1 = g->n[1], n2 = g->n[2];
    for (size_t t = 0; t < m->nf; t++) {
        const double *a = w + 3 * m->f[3 * t], *b = w + 3 * m->f[3 * t + 1],
                     *c = w + 3 * m->f[3 * t + 2];
        double area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if (area2 == 0)
            continue; /* vertical in projection: rays pass its edges, owned by neighbours */
        /* orient counter-clockwise in projection; an upward normal (area2 > 0) is an exit */
        const double *p0 = a, *p1 = area2 > 0 ? b : c, *p2 = area2 > 0 ? c : b;
        int delta = area2 > 0 ? -1 : +1;
        double xmin = fmin(a[0], fmin(b[0], c[0])), xmax = fmax(a[0], fmax(b[0], c[0]));
        double ymin = fmin(a[1], fmin(b[1], c[1])), ymax = fmax(a[1], fmax(b[1], c[1]));
        long i0 = (long)ceil((xmin - ox) / h - 0.5), i1 = (long)floor((xmax - ox) / h - 0.5);
        long j0 = (long)ceil((ymin - oy) / h - 0.5), j1 = (long)floor((ymax - oy) / h - 0.5);
        if (i0 < 0)
            i0 = 0;
        if (j0 < 0)
            j0 = 0;
        if (i1 > n0 - 1)
            i1 = n0 - 1;
        if (j1 > n1 - 1)
            j1 = n1 - 1;
        /* plane z(x, y) through the triangle */
        double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
        double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
        double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
        int own01 = owns_edge(p0, p1), own12 = owns_edge(p1, p2), own20 = owns_edge(p2, p0);
        for (long j = j0; j <= j1; j++) {
            double py = oy + (j + 0.5) * h;
            for (long i = i0; i <= i1; i++) {
                double px = ox + (i + 0.5) * h;
                double e01 = edge_fn(p0, p1, px, py), e12 = edge_fn(p1, p2, px, py),
                       e20 = edge_fn(p2, p0, px, py);
                if (e01 < 0 || e12 < 0 || e20 < 0)
                    continue;
                if ((e01 == 0 && !own01) || (e12 == 0 && !own12) || (e20 == 0 && !own20))
                    continue;
                if (nc == cap) {
                    cap *= 2;
                    crossing *ncr = realloc(cr, cap * sizeof *cr);
                    if (!ncr) {
                        free(w);
                        free(cr);
                        return uhpc_error_set(UHPC_ENOMEM, "out of memory voxelizing %s", m->path);
                    }
                    cr = ncr;
                }
                cr[nc].col = (int64_t)j * n0 + i;
                cr[nc].z = a[2] - (nx * (px - a[0]) + ny * (py - a[1])) / nz;
                cr[nc].delta = delta;
                nc++;
            }
        }
    }
    qsort(cr, nc, sizeof *cr, cmp_crossing);
    size_t set = 0;
    for (size_t s = 0; s < nc;) {
        size_t e = s;
        while (e < nc && cr[e].col == cr[s].col)
            e++;
        int64_t col = cr[s].col;
        int wind = 0;
        for (const crossing *q = cr + s, *qe = cr + e - 1; q < qe; q++) {
            wind += q->delta;
            if (wind == 0)
                continue;
            /* voxel centres strictly between crossing q and q+1 are inside */
            long k0 = (long)floor((q->z - oz) / h - 0.5) + 1;
            long k1 = (long)ceil((q[1].z - oz) / h - 0.5) - 1;
            if (k0 < 0)
                k0 = 0;
            if (k1 > n2 - 1)
                k1 = n2 - 1;
            for (long k = k0; k <= k1; k++) {
                vox[(size_t)k * n1 * n0 + (size_t)col] = value;
                set++;
            }
        }
        s = e;
    }
    free(w);
    free(cr);
    if (count)
        *count = set;
    return 0;
}
