/* Analytic triangle meshes for the geometry tests (generated here, independent of the library),
 * and writers for the mesh file formats the loader reads. */
#ifndef UHPC_TEST_MESHGEN_H
#define UHPC_TEST_MESHGEN_H
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    size_t nv, nf;
    double *v;
    int32_t *f;
} tmesh;

static inline void tm_free(tmesh *m)
{
    free(m->v);
    free(m->f);
    memset(m, 0, sizeof *m);
}

/* axis-aligned box [x0,x1] x [y0,y1] x [z0,z1], outward */
static inline tmesh tm_box(double x0, double y0, double z0, double x1, double y1, double z1)
{
    tmesh m = {8, 12, malloc(24 * sizeof(double)), malloc(36 * sizeof(int32_t))};
    double c[8][3] = {{x0, y0, z0}, {x1, y0, z0}, {x1, y1, z0}, {x0, y1, z0},
                      {x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}};
    int32_t f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
    memcpy(m.v, c, sizeof c);
    memcpy(m.f, f, sizeof f);
    return m;
}

/* icosphere of radius R (subdivided k times), outward */
static inline tmesh tm_sphere(double R, int k)
{
    const double t = (1 + sqrt(5.0)) / 2;
    double iv[12][3] = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                        {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
    int32_t ifc[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                          {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                          {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                          {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    size_t nf = 20, nv = 12;
    for (int s = 0; s < k; s++) {
        nf *= 4;
        nv = nv + nf / 4 * 3 / 2;
    }
    tmesh m = {0, 0, malloc(3 * nv * sizeof(double)), malloc(3 * nf * sizeof(int32_t))};
    memcpy(m.v, iv, sizeof iv);
    memcpy(m.f, ifc, sizeof ifc);
    m.nv = 12;
    m.nf = 20;
    for (int s = 0; s < k; s++) {
        /* midpoint per edge via a simple edge table (v_lo * nv_max + v_hi) */
        size_t ne = m.nf * 3 / 2, cap = 2 * ne + 1;
        int64_t *key = malloc(cap * sizeof(int64_t));
        int32_t *val = malloc(cap * sizeof(int32_t));
        for (size_t i = 0; i < cap; i++)
            key[i] = -1;
        int32_t *nfc = malloc(12 * m.nf * sizeof(int32_t));
        size_t nn = 0;
        for (size_t f = 0; f < m.nf; f++) {
            int32_t a[3] = {m.f[3 * f], m.f[3 * f + 1], m.f[3 * f + 2]}, mid[3];
            for (int e = 0; e < 3; e++) {
                int32_t p = a[e], q = a[(e + 1) % 3], lo = p < q ? p : q, hi = p < q ? q : p;
                int64_t kk = (int64_t)lo * 1000000007LL + hi;
                size_t hsh = (size_t)(kk % (int64_t)cap);
                while (key[hsh] != -1 && key[hsh] != kk)
                    hsh = (hsh + 1) % cap;
                if (key[hsh] == -1) {
                    key[hsh] = kk;
                    val[hsh] = (int32_t)m.nv;
                    for (int c = 0; c < 3; c++)
                        m.v[3 * m.nv + c] = 0.5 * (m.v[3 * p + c] + m.v[3 * q + c]);
                    m.nv++;
                }
                mid[e] = val[hsh];
            }
            int32_t t4[4][3] = {{a[0], mid[0], mid[2]},
                                {a[1], mid[1], mid[0]},
                                {a[2], mid[2], mid[1]},
                                {mid[0], mid[1], mid[2]}};
            memcpy(nfc + 3 * nn, t4, sizeof t4);
            nn += 4;
        }
        memcpy(m.f, nfc, 3 * nn * sizeof(int32_t));
        m.nf = nn;
        free(nfc);
        free(key);
        free(val);
    }
    for (size_t i = 0; i < m.nv; i++) {
        double *p = m.v + 3 * i, l = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        for (int c = 0; c < 3; c++)
            p[c] *= R / l;
    }
    return m;
}

/* torus around z: major radius R, minor radius r, nu x nv quads split into triangles, outward */
static inline tmesh tm_torus(double R, double r, int nu, int nv)
{
    tmesh m = {(size_t)nu * nv, (size_t)2 * nu * nv, malloc(3 * (size_t)nu * nv * sizeof(double)),
               malloc(6 * (size_t)nu * nv * sizeof(int32_t))};
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nv; j++) {
            double u = 2 * M_PI * i / nu, w = 2 * M_PI * j / nv;
            double *p = m.v + 3 * ((size_t)i * nv + j);
            p[0] = (R + r * cos(w)) * cos(u);
            p[1] = (R + r * cos(w)) * sin(u);
            p[2] = r * sin(w);
        }
    size_t k = 0;
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nv; j++) {
            int32_t a = i * nv + j, b = ((i + 1) % nu) * nv + j,
                    c = ((i + 1) % nu) * nv + (j + 1) % nv, d = i * nv + (j + 1) % nv;
            int32_t t[6] = {a, b, c, a, c, d};
            memcpy(m.f + 6 * k, t, sizeof t);
            k++;
        }
    return m;
}

/* signed volume by the divergence theorem (independent of the library) */
static inline double tm_volume(const tmesh *m)
{
    double v = 0;
    for (size_t t = 0; t < m->nf; t++) {
        const double *a = m->v + 3 * m->f[3 * t], *b = m->v + 3 * m->f[3 * t + 1],
                     *c = m->v + 3 * m->f[3 * t + 2];
        v += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
             a[2] * (b[0] * c[1] - b[1] * c[0]);
    }
    return v / 6;
}

static inline int tm_write_off(const tmesh *m, const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f, "OFF\n%zu %zu 0\n", m->nv, m->nf);
    for (size_t i = 0; i < m->nv; i++)
        fprintf(f, "%.17g %.17g %.17g\n", m->v[3 * i], m->v[3 * i + 1], m->v[3 * i + 2]);
    for (size_t t = 0; t < m->nf; t++)
        fprintf(f, "3 %d %d %d\n", m->f[3 * t], m->f[3 * t + 1], m->f[3 * t + 2]);
    return fclose(f);
}

static inline int tm_write_stl_ascii(const tmesh *m, const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f, "solid test\n");
    for (size_t t = 0; t < m->nf; t++) {
        fprintf(f, " facet normal 0 0 0\n  outer loop\n");
        for (int c = 0; c < 3; c++) {
            const double *p = m->v + 3 * m->f[3 * t + c];
            fprintf(f, "   vertex %.9g %.9g %.9g\n", p[0], p[1], p[2]);
        }
        fprintf(f, "  endloop\n endfacet\n");
    }
    fprintf(f, "endsolid test\n");
    return fclose(f);
}

/* binary STL (float32, as STL files are); `nan_at` >= 0 puts a NaN into that facet */
static inline int tm_write_stl_binary(const tmesh *m, const char *path, long nan_at)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    char hdr[80] = "uhpc test binary stl";
    fwrite(hdr, 1, 80, f);
    uint32_t n = (uint32_t)m->nf;
    fwrite(&n, 4, 1, f);
    for (size_t t = 0; t < m->nf; t++) {
        float rec[12] = {0};
        for (int c = 0; c < 3; c++)
            for (int k = 0; k < 3; k++)
                rec[3 + 3 * c + k] = (float)m->v[3 * m->f[3 * t + c] + k];
        if ((long)t == nan_at)
            rec[4] = NAN;
        fwrite(rec, 4, 12, f);
        uint16_t attr = 0;
        fwrite(&attr, 2, 1, f);
    }
    return fclose(f);
}

static inline int tm_write_obj(const tmesh *m, const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    for (size_t i = 0; i < m->nv; i++)
        fprintf(f, "v %.17g %.17g %.17g\n", m->v[3 * i], m->v[3 * i + 1], m->v[3 * i + 2]);
    for (size_t t = 0; t < m->nf; t++)
        fprintf(f, "f %d %d %d\n", m->f[3 * t] + 1, m->f[3 * t + 1] + 1, m->f[3 * t + 2] + 1);
    return fclose(f);
}

static inline int tm_write_ply(const tmesh *m, const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f,
            "ply\nformat ascii 1.0\nelement vertex %zu\nproperty double x\nproperty double y\n"
            "property double z\nelement face %zu\nproperty list uchar int vertex_indices\n"
            "end_header\n",
            m->nv, m->nf);
    for (size_t i = 0; i < m->nv; i++)
        fprintf(f, "%.17g %.17g %.17g\n", m->v[3 * i], m->v[3 * i + 1], m->v[3 * i + 2]);
    for (size_t t = 0; t < m->nf; t++)
        fprintf(f, "3 %d %d %d\n", m->f[3 * t], m->f[3 * t + 1], m->f[3 * t + 2]);
    return fclose(f);
}
#endif
