/* uhpc stitch, pairwise registration: phase correlation of the approximate overlap of two
 * neighbouring tiles (FFTW), the highest peaks checked by normalised cross-correlation (NCC) over
 * the real overlap each implies (a peak at p in an N-periodic correlation means a shift p or
 * p - N), and a sub-pixel fit of the NCC around the winner. This is the Fourier-shift method of
 * FIJI's stitching (paper ref. [28], Preibisch et al. 2009), which also checks 5 peaks by NCC and
 * rejects pairs below a correlation ("regression") threshold of 0.3. */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE /* qsort_r */
#endif
#include "stitch_private.h"
#include "uhpc/core.h"

#include <fftw3.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

const char *const uhpc_stitch_time_names[UHPC_STITCH_NTIMES] = {"probe", "register", "place",
                                                                "fuse"};

void uhpc_stitch_defaults(uhpc_stitch_params *p)
{
    memset(p, 0, sizeof *p);
    p->threshold = 0.3;
    p->peaks = 5;
    p->subpixel = 1;
    p->min_overlap = 0.05;
    p->max_shift = 0;
    p->rel_threshold = 2.5;
    p->abs_threshold = 3.5;
    p->blend = UHPC_BLEND_FIJI;
    p->blend_fraction = 0.2;
    p->interpolate = 1;
    p->bigtiff = -1;
    p->tiff_tile = 512;
    p->min_accepted = 0.5;
}

int stitch_threads(const uhpc_stitch_params *p)
{
    int n = p && p->threads > 0 ? p->threads : omp_get_max_threads();
    return n < 1 ? 1 : n;
}

/* ---- tile cache ---- */
int stitch_cache_init(stitch_cache *c, const uhpc_tileset *ts)
{
    memset(c, 0, sizeof *c);
    c->ts = ts;
    c->tile = uhpc_calloc(ts->n ? ts->n : 1, sizeof *c->tile, "tile cache");
    return c->tile ? 0 : -1;
}

int stitch_cache_get(stitch_cache *c, size_t i)
{
    if (c->tile[i].px)
        return 0;
    const uhpc_tileset *ts = c->ts;
    uhpc_image img;
    if (uhpc_image_read(ts->tile[i].path, &img))
        return -1;
    if (img.width != ts->width || img.height != ts->height || img.bits != ts->bits) {
        uhpc_image_free(&img);
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: tile changed since it was probed (now %zu x %zu, %d-bit; "
                              "expected %zu x %zu, %d-bit)",
                              ts->tile[i].path, img.width, img.height, img.bits, ts->width,
                              ts->height, ts->bits);
    }
    size_t n = img.width * img.height;
    uint16_t *px = malloc(n * sizeof *px);
    if (!px) {
        uhpc_image_free(&img);
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory for the tile", ts->tile[i].path);
    }
    for (size_t k = 0; k < n; k++)
        px[k] = (uint16_t)img.data[k]; /* integers 0..65535 by uhpc_image_read's contract */
    uhpc_image_free(&img);
    c->tile[i].px = px;
    c->tile[i].w = ts->width;
    c->tile[i].h = ts->height;
    c->bytes += n * sizeof *px;
    if (c->bytes > c->peak)
        c->peak = c->bytes;
    return 0;
}

void stitch_cache_release(stitch_cache *c, size_t i)
{
    if (c->tile[i].px) {
        free(c->tile[i].px);
        c->tile[i].px = NULL;
        c->bytes -= c->tile[i].w * c->tile[i].h * sizeof(uint16_t);
    }
}

void stitch_cache_free(stitch_cache *c)
{
    if (c->tile)
        for (size_t i = 0; i < c->ts->n; i++)
            stitch_cache_release(c, i);
    free(c->tile);
    c->tile = NULL;
}

/* ---- pair registration ---- */
static inline double vpx(const stitch_view *v, long x, long y)
{
    size_t k = (size_t)y * v->w + (size_t)x;
    return v->f ? v->f[k] : v->u[k];
}

/* Overlap of a with b placed at integer offset (dx, dy), in a's pixels. */
static int overlap_rect(const stitch_view *a, const stitch_view *b, long dx, long dy, long *x0,
                        long *x1, long *y0, long *y1)
{
    *x0 = dx > 0 ? dx : 0;
    *y0 = dy > 0 ? dy : 0;
    *x1 = dx + (long)b->w < (long)a->w ? dx + (long)b->w : (long)a->w;
    *y1 = dy + (long)b->h < (long)a->h ? dy + (long)b->h : (long)a->h;
    return *x1 > *x0 && *y1 > *y0;
}

/* Pearson correlation of a and b over their overlap at integer offset (dx, dy); 0 when either
 * side is constant there (a featureless tile carries no position information). */
static double ncc(const stitch_view *a, const stitch_view *b, long dx, long dy, size_t *count)
{
    long x0, x1, y0, y1;
    *count = 0;
    if (!overlap_rect(a, b, dx, dy, &x0, &x1, &y0, &y1))
        return 0;
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    for (long y = y0; y < y1; y++)
        for (long x = x0; x < x1; x++) {
            double u = vpx(a, x, y), v = vpx(b, x - dx, y - dy);
            sa += u, sb += v, saa += u * u, sbb += v * v, sab += u * v;
        }
    double n = (double)((x1 - x0) * (y1 - y0));
    *count = (size_t)n;
    double va = saa - sa * sa / n, vb = sbb - sb * sb / n, cab = sab - sa * sb / n;
    if (!(va > 1e-9 * n) || !(vb > 1e-9 * n))
        return 0;
    return cab / sqrt(va * vb);
}

/* Largest n' <= n whose prime factors are 2, 3, 5, 7 (fast FFTW sizes). */
static size_t smooth_below(size_t n)
{
    for (size_t m = n; m > 1; m--) {
        size_t k = m;
        while (k % 2 == 0)
            k /= 2;
        while (k % 3 == 0)
            k /= 3;
        while (k % 5 == 0)
            k /= 5;
        while (k % 7 == 0)
            k /= 7;
        if (k == 1)
            return m;
    }
    return 1;
}

/* Cosine taper over `taper` samples at both ends: the crops are not periodic, and their edges
 * would otherwise give the phase correlation a false peak at zero shift. */
double stitch_hann_taper(size_t i, size_t n, size_t taper)
{
    size_t d = i < n - 1 - i ? i : n - 1 - i;
    if (taper == 0 || d >= taper)
        return 1;
    return 0.5 - 0.5 * cos(M_PI * (d + 0.5) / (double)taper);
}

typedef struct {
    double v;
    long x, y;
} peak;

static int fftw_threads_ready;

int stitch_pair_view(const stitch_view *a, const stitch_view *b, const double nominal[2],
                     const uhpc_stitch_params *p, uhpc_stitch_link *link)
{
    link->shift[0] = link->shift[1] = NAN;
    link->r = link->r_phase = 0;
    link->peak_rank = -1;
    link->overlap_px = 0;
    link->status = UHPC_LINK_REJECTED;
    link->nominal[0] = nominal[0];
    link->nominal[1] = nominal[1];
    const long nx = lround(nominal[0]), ny = lround(nominal[1]);
    long ox0, ox1, oy0, oy1;
    if (!overlap_rect(a, b, nx, ny, &ox0, &ox1, &oy0, &oy1) || ox1 - ox0 < 8 || oy1 - oy0 < 8)
        return 0; /* nothing to compare: rejected */
    const size_t W = smooth_below((size_t)(ox1 - ox0)), H = smooth_below((size_t)(oy1 - oy0));
    const long cx = ox0 + ((ox1 - ox0) - (long)W) / 2, cy = oy0 + ((oy1 - oy0) - (long)H) / 2;
    const size_t WC = W / 2 + 1;
    float *fa = fftwf_malloc(sizeof(float) * W * H), *fb = fftwf_malloc(sizeof(float) * W * H);
    fftwf_complex *ca = fftwf_malloc(sizeof(fftwf_complex) * WC * H);
    fftwf_complex *cb = fftwf_malloc(sizeof(fftwf_complex) * WC * H);
    if (!fa || !fb || !ca || !cb) {
        fftwf_free(fa), fftwf_free(fb), fftwf_free(ca), fftwf_free(cb);
        return uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory for a %zu x %zu correlation", W,
                              H);
    }
    /* crops of the approximate overlap, mean removed, edges tapered */
    double ma = 0, mb = 0;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            ma += vpx(a, cx + (long)x, cy + (long)y);
            mb += vpx(b, cx + (long)x - nx, cy + (long)y - ny);
        }
    ma /= (double)(W * H);
    mb /= (double)(W * H);
    const size_t tx = W / 8 > 1 ? W / 8 : 1, ty = H / 8 > 1 ? H / 8 : 1;
    for (size_t y = 0; y < H; y++) {
        double wy = stitch_hann_taper(y, H, ty);
        for (size_t x = 0; x < W; x++) {
            double w = wy * stitch_hann_taper(x, W, tx);
            fa[y * W + x] = (float)(w * (vpx(a, cx + (long)x, cy + (long)y) - ma));
            fb[y * W + x] = (float)(w * (vpx(b, cx + (long)x - nx, cy + (long)y - ny) - mb));
        }
    }
    fftwf_plan pa, pb, pi;
    /* FFTW's planner is not thread-safe (same named section as the band-pass); plans here are
     * single-threaded because the pairs themselves run in parallel */
#pragma omp critical(uhpc_fftw_plan)
    {
        if (!fftw_threads_ready) {
            fftwf_init_threads();
            fftw_threads_ready = 1;
        }
        fftwf_plan_with_nthreads(1);
        pa = fftwf_plan_dft_r2c_2d((int)H, (int)W, fa, ca, FFTW_ESTIMATE);
        pb = fftwf_plan_dft_r2c_2d((int)H, (int)W, fb, cb, FFTW_ESTIMATE);
        pi = fftwf_plan_dft_c2r_2d((int)H, (int)W, ca, fa, FFTW_ESTIMATE);
    }
    fftwf_execute(pa);
    fftwf_execute(pb);
    /* normalised cross-power spectrum A conj(B): with b(u) = a(u + e), B = A exp(2 pi i k e / N),
     * so A conj(B) / |.| = exp(-2 pi i k e / N), whose inverse (FFTW's backward transform has the
     * + sign) is a delta at u = e: the true offset is nominal + e */
    for (size_t k = 0; k < WC * H; k++) {
        float ar = ca[k][0], ai = ca[k][1], br = cb[k][0], bi = -cb[k][1];
        float re = ar * br - ai * bi, im = ar * bi + ai * br;
        float m = sqrtf(re * re + im * im);
        if (m > 1e-20f) {
            ca[k][0] = re / m;
            ca[k][1] = im / m;
        } else {
            ca[k][0] = ca[k][1] = 0;
        }
    }
    fftwf_execute(pi);
#pragma omp critical(uhpc_fftw_plan)
    {
        fftwf_destroy_plan(pa);
        fftwf_destroy_plan(pb);
        fftwf_destroy_plan(pi);
    }
    /* the highest local maxima (8-neighbourhood, periodic) */
    int K = p->peaks > 0 ? p->peaks : 1;
    if (K > 64)
        K = 64;
    peak top[64];
    int nt = 0;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            float v = fa[y * W + x];
            if (nt == K && v <= top[K - 1].v)
                continue;
            int is_max = 1;
            for (int j = -1; j <= 1 && is_max; j++)
                for (int i = -1; i <= 1; i++) {
                    if (!i && !j)
                        continue;
                    size_t xx = (x + W + (size_t)(long)i) % W, yy = (y + H + (size_t)(long)j) % H;
                    float u = fa[yy * W + xx];
                    /* ties: the first in raster order wins */
                    if (u > v || (u == v && (yy * W + xx) < (y * W + x))) {
                        is_max = 0;
                        break;
                    }
                }
            if (!is_max)
                continue;
            int k = nt < K ? nt++ : K - 1;
            while (k > 0 && top[k - 1].v < v) {
                top[k] = top[k - 1];
                k--;
            }
            top[k] = (peak){v, (long)x, (long)y};
        }
    fftwf_free(fa), fftwf_free(fb), fftwf_free(ca), fftwf_free(cb);
    /* candidates: every peak means e or e - N per axis; the NCC over the real overlap decides */
    const double min_area = 0.2 * (double)((ox1 - ox0) * (oy1 - oy0));
    /* default search radius: the narrow side of the approximate overlap. A neighbour can only be
     * off by about that much along the overlap axis before the tiles stop overlapping, and a
     * larger error across it would be a gross stage failure; without the limit, small chance
     * overlaps of piecewise-flat BSE phases reach NCC > 0.3 (measured on a wrong layout). */
    const double max_shift = p->max_shift > 0 ? p->max_shift
                             : p->max_shift == 0
                                 ? (double)(ox1 - ox0 < oy1 - oy0 ? ox1 - ox0 : oy1 - oy0)
                                 : INFINITY;
    double best = -2;
    long bx = 0, by = 0;
    for (int k = 0; k < nt; k++)
        for (int sx = 0; sx < 2; sx++)
            for (int sy = 0; sy < 2; sy++) {
                if ((sx && top[k].x == 0) || (sy && top[k].y == 0))
                    continue;
                long ex = top[k].x - (sx ? (long)W : 0), ey = top[k].y - (sy ? (long)H : 0);
                if (hypot((double)ex, (double)ey) > max_shift)
                    continue;
                long dx = nx + ex, dy = ny + ey, x0, x1, y0, y1;
                if (!overlap_rect(a, b, dx, dy, &x0, &x1, &y0, &y1) || x1 - x0 < 8 || y1 - y0 < 8 ||
                    (double)((x1 - x0) * (y1 - y0)) < min_area)
                    continue;
                size_t cnt;
                double r = ncc(a, b, dx, dy, &cnt);
                if (r > best) {
                    best = r;
                    bx = dx, by = dy;
                    link->peak_rank = k;
                    link->r_phase = top[k].v;
                    link->overlap_px = cnt;
                }
            }
    if (best < -1)
        return 0; /* no admissible candidate: rejected */
    link->r = best;
    double fx = 0, fy = 0;
    if (p->subpixel) {
        /* least-squares quadric f = c + b1 x + b2 y + d x^2 + e xy + g y^2 through the NCC on the
         * 3 x 3 integer shifts around the winner; its vertex is the sub-pixel shift */
        double f[3][3];
        size_t cnt;
        /* the phase-correlation peak can sit one pixel beside the NCC maximum (window, noise):
         * climb to the integer NCC maximum first, so that the vertex lies within +-0.5 px */
        for (int step = 0; step < 8; step++) {
            int mi = 0, mj = 0;
            for (int j = -1; j <= 1; j++)
                for (int i = -1; i <= 1; i++)
                    f[j + 1][i + 1] = (i || j) ? ncc(a, b, bx + i, by + j, &cnt) : best;
            for (int j = -1; j <= 1; j++)
                for (int i = -1; i <= 1; i++)
                    if (f[j + 1][i + 1] > f[mj + 1][mi + 1])
                        mi = i, mj = j;
            if (!mi && !mj)
                break;
            bx += mi, by += mj;
            best = f[mj + 1][mi + 1];
            link->r = best;
            if (step == 7)
                break;
        }
        if (!(f[1][1] >= f[0][0] && f[1][1] >= f[0][1] && f[1][1] >= f[0][2] &&
              f[1][1] >= f[1][0] && f[1][1] >= f[1][2] && f[1][1] >= f[2][0] &&
              f[1][1] >= f[2][1] && f[1][1] >= f[2][2]))
            goto integer; /* still climbing after 8 steps: no clean maximum */
        double b1 = 0, b2 = 0, e = 0, cxm[3] = {0}, cym[3] = {0};
        for (int j = -1; j <= 1; j++)
            for (int i = -1; i <= 1; i++) {
                double v = f[j + 1][i + 1];
                b1 += i * v / 6.0;
                b2 += j * v / 6.0;
                e += i * j * v / 4.0;
                cxm[i + 1] += v / 3.0;
                cym[j + 1] += v / 3.0;
            }
        double d = (cxm[0] + cxm[2]) / 2 - cxm[1], g = (cym[0] + cym[2]) / 2 - cym[1];
        double det = 4 * d * g - e * e;
        if (d < 0 && det > 0) {
            fx = (-b1 * 2 * g + e * b2) / det;
            fy = (-2 * d * b2 + e * b1) / det;
        }
        if (!(fabs(fx) <= 1 && fabs(fy) <= 1)) {
            /* not a clean peak: per-axis parabolas, else stay on the integer shift */
            double px = f[1][0] - 2 * f[1][1] + f[1][2], py = f[0][1] - 2 * f[1][1] + f[2][1];
            fx = px < 0 ? 0.5 * (f[1][0] - f[1][2]) / px : 0;
            fy = py < 0 ? 0.5 * (f[0][1] - f[2][1]) / py : 0;
            if (!(fabs(fx) <= 1))
                fx = 0;
            if (!(fabs(fy) <= 1))
                fy = 0;
        }
    }
integer:
    link->shift[0] = (double)bx + fx;
    link->shift[1] = (double)by + fy;
    link->status = best >= p->threshold ? UHPC_LINK_OK : UHPC_LINK_REJECTED;
    return 0;
}

int uhpc_stitch_pair(const uhpc_image *a, const uhpc_image *b, const double nominal[2],
                     const uhpc_stitch_params *p, uhpc_stitch_link *link)
{
    stitch_view va = {a->data, NULL, a->width, a->height};
    stitch_view vb = {b->data, NULL, b->width, b->height};
    return stitch_pair_view(&va, &vb, nominal, p, link);
}

/* ---- all pairs of a tile set ---- */
static double overlap_area(const uhpc_tileset *ts, size_t i, size_t j)
{
    double dx = ts->tile[j].x0 - ts->tile[i].x0, dy = ts->tile[j].y0 - ts->tile[i].y0;
    double ow = (double)ts->width - fabs(dx), oh = (double)ts->height - fabs(dy);
    return ow > 0 && oh > 0 ? ow * oh : 0;
}

typedef struct {
    size_t key, idx;
} link_key;

static int cmp_key(const void *a, const void *b)
{
    const link_key *p = a, *q = b;
    return p->key != q->key ? (p->key < q->key ? -1 : 1) : (p->idx < q->idx ? -1 : p->idx > q->idx);
}

static int cmp_sweep(const void *a, const void *b, void *ctx)
{
    const uhpc_tileset *ts = ctx;
    size_t i = *(const size_t *)a, j = *(const size_t *)b;
    if (ts->tile[i].y0 != ts->tile[j].y0)
        return ts->tile[i].y0 < ts->tile[j].y0 ? -1 : 1;
    if (ts->tile[i].x0 != ts->tile[j].x0)
        return ts->tile[i].x0 < ts->tile[j].x0 ? -1 : 1;
    return i < j ? -1 : i > j;
}

int uhpc_stitch_register(const uhpc_tileset *ts, const uhpc_stitch_params *p, uhpc_stitch_result *r)
{
    double t0 = uhpc_now();
    free(r->link);
    r->link = NULL;
    r->nlinks = 0;
    const double min_area = p->min_overlap * (double)ts->width * (double)ts->height;
    size_t cap = 0, nl = 0;
    uhpc_stitch_link *links = NULL;
    for (size_t i = 0; i < ts->n; i++)
        for (size_t j = i + 1; j < ts->n; j++) {
            double ar = overlap_area(ts, i, j);
            if (ar <= 0 || ar < min_area)
                continue;
            if (nl == cap) {
                cap = cap ? 2 * cap : 64;
                void *nn = realloc(links, cap * sizeof *links);
                if (!nn) {
                    free(links);
                    return uhpc_error_set(UHPC_ENOMEM, "out of memory for the tile graph");
                }
                links = nn;
            }
            memset(&links[nl], 0, sizeof *links);
            links[nl].a = i;
            links[nl].b = j;
            links[nl].nominal[0] = ts->tile[j].x0 - ts->tile[i].x0;
            links[nl].nominal[1] = ts->tile[j].y0 - ts->tile[i].y0;
            links[nl].residual = links[nl].residual_dropped = NAN;
            nl++;
        }
    r->link = links;
    r->nlinks = nl;
    if (nl == 0 && ts->n > 1)
        uhpc_note("stitch: no two tiles overlap by %.0f %% of a tile; every tile keeps its "
                  "approximate position",
                  100 * p->min_overlap);
    /* sweep order (top to bottom): pairs are processed in the order of their later tile so that
     * a tile is read once and freed when its last pair is done */
    size_t *order = malloc((ts->n + 1) * sizeof *order), *rank = malloc((ts->n + 1) * sizeof *rank);
    size_t *uses = calloc(ts->n + 1, sizeof *uses);
    link_key *keys = malloc((nl + 1) * sizeof *keys);
    stitch_cache cache;
    int rc = -1, nth = stitch_threads(p);
    if (!order || !rank || !uses || !keys || stitch_cache_init(&cache, ts)) {
        free(order), free(rank), free(uses), free(keys);
        return uhpc_error_set(UHPC_ENOMEM, "out of memory for the tile graph");
    }
    for (size_t i = 0; i < ts->n; i++)
        order[i] = i;
    qsort_r(order, ts->n, sizeof *order, cmp_sweep, (void *)ts);
    for (size_t k = 0; k < ts->n; k++)
        rank[order[k]] = k;
    for (size_t l = 0; l < nl; l++) {
        size_t ra = rank[links[l].a], rb = rank[links[l].b];
        keys[l].key = (ra > rb ? ra : rb) * (ts->n + 1) + (ra < rb ? ra : rb);
        keys[l].idx = l;
        uses[links[l].a]++;
        uses[links[l].b]++;
    }
    qsort(keys, nl, sizeof *keys, cmp_key);
    size_t fft_bytes = 0;
    uhpc_progress prog;
    uhpc_progress_start(&prog, "stitch: registering pairs", (double)nl, uhpc_quiet);
    const size_t batch = (size_t)(4 * nth) > 8 ? (size_t)(4 * nth) : 8;
    for (size_t s = 0; s < nl; s += batch) {
        size_t e = s + batch < nl ? s + batch : nl;
        for (size_t k = s; k < e; k++) {
            const uhpc_stitch_link *L = &links[keys[k].idx];
            if (stitch_cache_get(&cache, L->a) || stitch_cache_get(&cache, L->b))
                goto done;
        }
        if (uhpc_interrupted()) {
            uhpc_error_set(UHPC_EINTERRUPTED, "stitch: interrupted during registration");
            goto done;
        }
        int fail = 0, fcode = 0;
        char fmsg[1024] = "";
#pragma omp parallel for schedule(dynamic, 1) num_threads(nth)
        for (size_t k = s; k < e; k++) {
            uhpc_stitch_link *L = &links[keys[k].idx];
            const stitch_pix *A = &cache.tile[L->a], *B = &cache.tile[L->b];
            stitch_view va = {NULL, A->px, A->w, A->h}, vb = {NULL, B->px, B->w, B->h};
            double nom[2] = {L->nominal[0], L->nominal[1]};
            double res[2] = {L->residual, L->residual_dropped};
            if (stitch_pair_view(&va, &vb, nom, p, L)) {
#pragma omp critical(uhpc_stitch_err)
                if (!fail) {
                    fail = 1;
                    fcode = uhpc_error_code();
                    snprintf(fmsg, sizeof fmsg, "%s", uhpc_error_message());
                }
            }
            L->residual = res[0];
            L->residual_dropped = res[1];
        }
        if (fail) {
            uhpc_error_set(fcode, "%s", fmsg);
            goto done;
        }
        for (size_t k = s; k < e; k++) {
            const uhpc_stitch_link *L = &links[keys[k].idx];
            double ow = (double)ts->width - fabs(L->nominal[0]);
            double oh = (double)ts->height - fabs(L->nominal[1]);
            size_t fb =
                (size_t)(ow > 0 && oh > 0 ? ow * oh : 0) * 24; /* 2 real + 2 complex arrays */
            if (fb > fft_bytes)
                fft_bytes = fb;
            if (--uses[L->a] == 0)
                stitch_cache_release(&cache, L->a);
            if (--uses[L->b] == 0)
                stitch_cache_release(&cache, L->b);
        }
        uhpc_progress_update(&prog, (double)e);
    }
    uhpc_progress_finish(&prog);
    r->nrejected = 0;
    for (size_t l = 0; l < nl; l++)
        r->nrejected += links[l].status == UHPC_LINK_REJECTED;
    rc = 0;
done:
    r->peak_bytes[UHPC_STITCH_T_REGISTER] = cache.peak + (size_t)nth * fft_bytes;
    stitch_cache_free(&cache);
    free(order), free(rank), free(uses), free(keys);
    r->timings_s[UHPC_STITCH_T_REGISTER] = uhpc_now() - t0;
    return rc;
}
