/* uhpc stitch, global placement: the tile positions that best agree, in the weighted least-squares
 * sense, with every accepted pairwise shift (weights = the pair's NCC, as FIJI's
 * GlobalOptimization uses the cross-correlation as point-match weight), followed by FIJI's
 * iterative removal of bad links: while the largest link residual exceeds rel_threshold (2.5)
 * times the mean and 0.95 px, or the mean exceeds abs_threshold (3.5 px), the worst link is
 * dropped and the system solved again (paper ref. [28]).
 * Tiles left without accepted links (a featureless tile, or a group cut off by dropped links) are
 * then placed as rigid groups from the approximate offsets of their links to the rest - the
 * "two-round, metadata for unconnected tiles" strategy of FIJI's successor BigStitcher - and
 * reported as placed_by_layout. */
#include "stitch_private.h"
#include "uhpc/core.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define STITCH_MAX_COMPONENT 4000 /* dense normal equations: 4000^2 doubles = 128 MB */

static size_t uf_find(size_t *par, size_t i)
{
    while (par[i] != i) {
        par[i] = par[par[i]];
        i = par[i];
    }
    return i;
}

typedef struct {
    size_t a, b;
    double w, dx, dy; /* want pos[b] - pos[a] = (dx, dy) */
} edge;

/* Weighted least squares on a graph: in every connected component the node `anchor_rank`
 * prefers (lowest rank) keeps its value of (x, y); the others are solved from the edges
 * (Laplacian normal equations, Cholesky). comp receives the component of each node. */
static int ls_graph(size_t n, const edge *e, size_t ne, const double *anchor_rank, double *x,
                    double *y, size_t *comp, size_t *ncomp)
{
    size_t *par = malloc(n * sizeof *par), *idx = malloc(n * sizeof *idx);
    size_t *members = malloc(n * sizeof *members);
    int rc = -1;
    if (!par || !idx || !members) {
        uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory for the placement");
        goto done;
    }
    for (size_t i = 0; i < n; i++)
        par[i] = i;
    for (size_t k = 0; k < ne; k++) {
        size_t ra = uf_find(par, e[k].a), rb = uf_find(par, e[k].b);
        if (ra != rb)
            par[ra > rb ? ra : rb] = ra < rb ? ra : rb;
    }
    /* components numbered by their lowest node */
    size_t nc = 0;
    for (size_t i = 0; i < n; i++) {
        size_t r = uf_find(par, i);
        comp[i] = r == i ? nc++ : comp[r];
    }
    *ncomp = nc;
    for (size_t c = 0; c < nc; c++) {
        size_t m = 0, anchor = SIZE_MAX;
        for (size_t i = 0; i < n; i++)
            if (comp[i] == c) {
                members[m++] = i;
                if (anchor == SIZE_MAX || anchor_rank[i] < anchor_rank[anchor])
                    anchor = i;
            }
        if (m == 1)
            continue;
        if (m > STITCH_MAX_COMPONENT) {
            uhpc_error_set(UHPC_ETOOBIG,
                           "stitch: %zu connected tiles exceed the %d the dense placement "
                           "solver handles",
                           m, STITCH_MAX_COMPONENT);
            goto done;
        }
        size_t u = 0;
        for (size_t k = 0; k < m; k++)
            idx[members[k]] = members[k] == anchor ? SIZE_MAX : u++;
        gsl_matrix *A = gsl_matrix_calloc(u, u);
        gsl_matrix *B = gsl_matrix_calloc(u, 2);
        if (!A || !B) {
            gsl_matrix_free(A);
            gsl_matrix_free(B);
            uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory for the placement");
            goto done;
        }
        /* normal equations of sum w ((p_b - p_a) - d)^2 with the anchor moved to the right side */
        for (size_t k = 0; k < ne; k++) {
            if (comp[e[k].a] != c)
                continue;
            size_t ia = idx[e[k].a], ib = idx[e[k].b];
            double w = e[k].w, d[2] = {e[k].dx, e[k].dy};
            double pa[2] = {x[e[k].a], y[e[k].a]}, pb[2] = {x[e[k].b], y[e[k].b]};
            if (ia != SIZE_MAX)
                *gsl_matrix_ptr(A, ia, ia) += w;
            if (ib != SIZE_MAX)
                *gsl_matrix_ptr(A, ib, ib) += w;
            if (ia != SIZE_MAX && ib != SIZE_MAX) {
                *gsl_matrix_ptr(A, ia, ib) -= w;
                *gsl_matrix_ptr(A, ib, ia) -= w;
            }
            for (int dim = 0; dim < 2; dim++) {
                if (ib != SIZE_MAX)
                    *gsl_matrix_ptr(B, ib, dim) += w * (d[dim] + (ia == SIZE_MAX ? pa[dim] : 0));
                if (ia != SIZE_MAX)
                    *gsl_matrix_ptr(B, ia, dim) += w * (-d[dim] + (ib == SIZE_MAX ? pb[dim] : 0));
            }
        }
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = gsl_linalg_cholesky_decomp1(A);
        for (int dim = 0; !st && dim < 2; dim++) {
            gsl_vector_view col = gsl_matrix_column(B, (size_t)dim);
            st = gsl_linalg_cholesky_svx(A, &col.vector);
        }
        gsl_set_error_handler(old);
        if (st) {
            gsl_matrix_free(A);
            gsl_matrix_free(B);
            uhpc_error_set(UHPC_EINTERNAL, "stitch: placement normal equations are singular (%s)",
                           gsl_strerror(st));
            goto done;
        }
        for (size_t k = 0; k < m; k++) {
            size_t i = members[k];
            if (idx[i] != SIZE_MAX) {
                x[i] = gsl_matrix_get(B, idx[i], 0);
                y[i] = gsl_matrix_get(B, idx[i], 1);
            }
        }
        gsl_matrix_free(A);
        gsl_matrix_free(B);
    }
    rc = 0;
done:
    free(par);
    free(idx);
    free(members);
    return rc;
}

int uhpc_stitch_solve(size_t n, const double *x0, const double *y0, uhpc_stitch_link *links,
                      size_t nlinks, const uhpc_stitch_params *p, double *x, double *y,
                      int *component, int *placed_by_layout, int *ncomponents, int *rounds)
{
    edge *e = malloc((nlinks + 1) * sizeof *e);
    size_t *map = malloc((nlinks + 1) * sizeof *map), *comp = malloc((n + 1) * sizeof *comp);
    size_t *csize = calloc(n + 1, sizeof *csize), *ccomp = malloc((n + 1) * sizeof *ccomp);
    double *rank = malloc((n + 1) * sizeof *rank), *sx = calloc(n + 1, sizeof *sx);
    double *sy = calloc(n + 1, sizeof *sy), *crank = calloc(n + 1, sizeof *crank);
    int rc = -1, round = 0;
    size_t nc = 0;
    if (!e || !map || !comp || !csize || !ccomp || !rank || !sx || !sy || !crank) {
        uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory for the placement");
        goto done;
    }
    for (size_t l = 0; l < nlinks; l++) {
        if (links[l].status == UHPC_LINK_DROPPED)
            links[l].status = UHPC_LINK_OK; /* solving again starts from the registration */
        links[l].drop_round = 0;
        links[l].residual = links[l].residual_dropped = NAN;
        if (links[l].a >= n || links[l].b >= n || links[l].a == links[l].b) {
            uhpc_error_set(UHPC_EINVAL, "stitch: link %zu joins tiles %zu and %zu of %zu", l,
                           links[l].a, links[l].b, n);
            goto done;
        }
    }
    for (size_t i = 0; i < n; i++)
        rank[i] = (double)i;
    for (;;) {
        round++;
        size_t ne = 0;
        for (size_t l = 0; l < nlinks; l++)
            if (links[l].status == UHPC_LINK_OK) {
                /* FIJI weights point matches by the correlation; keep a floor so that a
                 * threshold of 0 cannot produce a zero-weight (singular) equation */
                double w = links[l].r > 1e-3 ? links[l].r : 1e-3;
                e[ne] = (edge){links[l].a, links[l].b, w, links[l].shift[0], links[l].shift[1]};
                map[ne++] = l;
            }
        for (size_t i = 0; i < n; i++)
            x[i] = x0[i], y[i] = y0[i];
        if (ls_graph(n, e, ne, rank, x, y, comp, &nc))
            goto done;
        if (ne == 0)
            break;
        double sum = 0, mx = -1;
        size_t worst = 0;
        for (size_t k = 0; k < ne; k++) {
            size_t l = map[k];
            double res = hypot(x[e[k].b] - x[e[k].a] - e[k].dx, y[e[k].b] - y[e[k].a] - e[k].dy);
            links[l].residual = res;
            sum += res;
            if (res > mx)
                mx = res, worst = l;
        }
        double mean = sum / (double)ne;
        if (!((mean * p->rel_threshold < mx && mx > 0.95) || mean > p->abs_threshold))
            break;
        links[worst].status = UHPC_LINK_DROPPED;
        links[worst].drop_round = round;
        links[worst].residual_dropped = mx;
        links[worst].residual = NAN;
    }
    for (size_t l = 0; l < nlinks; l++)
        if (links[l].status != UHPC_LINK_OK)
            links[l].residual = NAN;
    /* second round: components of accepted links as rigid bodies, joined by the approximate
     * offsets of every candidate pair between them; the largest keeps its place */
    for (size_t i = 0; i < n; i++)
        csize[comp[i]]++;
    for (size_t c = 0; c < nc; c++)
        crank[c] = -(double)csize[c] * (double)(n + 1) + (double)c; /* largest first */
    size_t ne = 0;
    for (size_t l = 0; l < nlinks; l++) {
        size_t ca = comp[links[l].a], cb = comp[links[l].b];
        if (ca == cb)
            continue;
        /* (x_b + s_cb) - (x_a + s_ca) = nominal  =>  s_cb - s_ca = nominal - (x_b - x_a) */
        e[ne++] = (edge){ca, cb, 1.0, links[l].nominal[0] - (x[links[l].b] - x[links[l].a]),
                         links[l].nominal[1] - (y[links[l].b] - y[links[l].a])};
    }
    size_t ngroups;
    if (ls_graph(nc, e, ne, crank, sx, sy, ccomp, &ngroups))
        goto done;
    /* number components: 0 = the largest, then by size */
    size_t *order = (size_t *)map; /* reuse: nc <= n and map has nlinks + 1 entries */
    if (nc > nlinks + 1) {
        free(map);
        map = malloc(nc * sizeof *map);
        if (!map) {
            uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory");
            goto done;
        }
        order = map;
    }
    for (size_t c = 0; c < nc; c++)
        order[c] = c;
    for (size_t i = 1; i < nc; i++) /* insertion sort by crank (nc is small) */
        for (size_t j = i; j > 0 && crank[order[j]] < crank[order[j - 1]]; j--) {
            size_t t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
        }
    for (size_t k = 0; k < nc; k++)
        ccomp[order[k]] = k; /* ccomp now: component -> reported number */
    for (size_t i = 0; i < n; i++) {
        size_t c = comp[i];
        x[i] += sx[c];
        y[i] += sy[c];
        if (component)
            component[i] = (int)ccomp[c];
        if (placed_by_layout)
            placed_by_layout[i] = ccomp[c] != 0;
    }
    if (ncomponents)
        *ncomponents = (int)nc;
    if (rounds)
        *rounds = round;
    rc = 0;
done:
    free(e), free(map), free(comp), free(csize), free(ccomp), free(rank), free(sx), free(sy);
    free(crank);
    return rc;
}

int uhpc_stitch_place(const uhpc_tileset *ts, const uhpc_stitch_params *p, uhpc_stitch_result *r)
{
    double t0 = uhpc_now();
    size_t n = ts->n;
    free(r->x), free(r->y), free(r->component), free(r->placed_by_layout);
    r->x = calloc(n + 1, sizeof *r->x);
    r->y = calloc(n + 1, sizeof *r->y);
    r->component = calloc(n + 1, sizeof *r->component);
    r->placed_by_layout = calloc(n + 1, sizeof *r->placed_by_layout);
    double *x0 = malloc((n + 1) * sizeof *x0), *y0 = malloc((n + 1) * sizeof *y0);
    int rc = -1;
    if (!r->x || !r->y || !r->component || !r->placed_by_layout || !x0 || !y0) {
        uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory for %zu positions", n);
        goto done;
    }
    r->n = n;
    size_t accepted = 0;
    for (size_t l = 0; l < r->nlinks; l++)
        accepted += r->link[l].status != UHPC_LINK_REJECTED;
    /* at the limit already: a wrong order of a serpentine set rejects exactly half the pairs of
     * a 3 x 3 grid, and the rest places some tiles in swapped cells */
    if (r->nlinks && p->min_accepted > 0 &&
        (double)accepted <= p->min_accepted * (double)r->nlinks) {
        char list[1200] = "";
        size_t shown = 0, len = 0;
        for (size_t l = 0; l < r->nlinks; l++) {
            if (r->link[l].status != UHPC_LINK_REJECTED)
                continue;
            if (shown++ == 8) {
                snprintf(list + len, sizeof list - len, ", ...");
                break;
            }
            const char *a = strrchr(ts->tile[r->link[l].a].path, '/');
            const char *b = strrchr(ts->tile[r->link[l].b].path, '/');
            a = a ? a + 1 : ts->tile[r->link[l].a].path;
            b = b ? b + 1 : ts->tile[r->link[l].b].path;
            int k = snprintf(list + len, sizeof list - len, "%s%.60s-%.60s (r = %.2f)",
                             len ? ", " : "", a, b, r->link[l].r);
            if (k > 0)
                len = len + (size_t)k < sizeof list ? len + (size_t)k : sizeof list - 1;
        }
        uhpc_error_set(UHPC_EINVAL,
                       "%s: only %zu of %zu neighbouring tile pairs correlate (NCC >= %g), at or "
                       "below the accepted fraction %g: the layout is probably wrong; rejected: "
                       "%s; check the grid, overlap and the tile order (--order row, column, "
                       "snake-row, snake-column; --start corner)",
                       ts->source[0] ? ts->source : "stitch", accepted, r->nlinks, p->threshold,
                       p->min_accepted, list);
        r->layout_suspect = 1;
        goto done;
    }
    for (size_t i = 0; i < n; i++)
        x0[i] = ts->tile[i].x0, y0[i] = ts->tile[i].y0;
    if (uhpc_stitch_solve(n, x0, y0, r->link, r->nlinks, p, r->x, r->y, r->component,
                          r->placed_by_layout, &r->ncomponents, &r->rounds))
        goto done;
    r->ndropped = 0;
    double sum = 0, mx = 0;
    size_t used = 0;
    for (size_t l = 0; l < r->nlinks; l++) {
        r->ndropped += r->link[l].status == UHPC_LINK_DROPPED;
        if (r->link[l].status == UHPC_LINK_OK) {
            sum += r->link[l].residual;
            mx = r->link[l].residual > mx ? r->link[l].residual : mx;
            used++;
        }
    }
    r->residual_mean = used ? sum / (double)used : 0;
    r->residual_max = mx;
    if (stitch_geometry(ts, p, r, r->x, r->y))
        goto done;
    rc = 0;
done:
    free(x0);
    free(y0);
    /* dominated by the dense normal equations of the largest component */
    r->peak_bytes[UHPC_STITCH_T_PLACE] = r->nlinks * sizeof(edge) + n * n * sizeof(double);
    r->timings_s[UHPC_STITCH_T_PLACE] = uhpc_now() - t0;
    return rc;
}

/* Bounding box of the placed tiles, the crop inside it, and positions in mosaic.tif pixels. */
int stitch_geometry(const uhpc_tileset *ts, const uhpc_stitch_params *p, uhpc_stitch_result *r,
                    const double *xs, const double *ys)
{
    double minx = INFINITY, miny = INFINITY, maxx = -INFINITY, maxy = -INFINITY;
    for (size_t i = 0; i < ts->n; i++) {
        double xi = p->interpolate ? xs[i] : floor(xs[i] + 0.5);
        double yi = p->interpolate ? ys[i] : floor(ys[i] + 0.5);
        minx = fmin(minx, xi), miny = fmin(miny, yi);
        maxx = fmax(maxx, xi + (double)ts->width), maxy = fmax(maxy, yi + (double)ts->height);
    }
    double ox = floor(minx), oy = floor(miny);
    r->full_width = (size_t)ceil(maxx - ox);
    r->full_height = (size_t)ceil(maxy - oy);
    r->crop_x = r->crop_y = 0;
    r->width = r->full_width;
    r->height = r->full_height;
    if (p->crop[2] > 0 || p->crop[3] > 0) {
        long cx = p->crop[0], cy = p->crop[1], cw = p->crop[2], ch = p->crop[3];
        if (cx < 0 || cy < 0 || cw <= 0 || ch <= 0 || (size_t)(cx + cw) > r->full_width ||
            (size_t)(cy + ch) > r->full_height)
            return uhpc_error_set(UHPC_ERANGE,
                                  "--crop %ld,%ld,%ld,%ld: outside the %zu x %zu mosaic (x, y >= "
                                  "0, w, h > 0, x + w <= %zu, y + h <= %zu)",
                                  cx, cy, cw, ch, r->full_width, r->full_height, r->full_width,
                                  r->full_height);
        r->crop_x = cx;
        r->crop_y = cy;
        r->width = (size_t)cw;
        r->height = (size_t)ch;
    }
    for (size_t i = 0; i < ts->n; i++) {
        double xi = p->interpolate ? xs[i] : floor(xs[i] + 0.5);
        double yi = p->interpolate ? ys[i] : floor(ys[i] + 0.5);
        r->x[i] = xi - ox - (double)r->crop_x;
        r->y[i] = yi - oy - (double)r->crop_y;
    }
    r->bits = ts->bits;
    r->pixel_size_um = p->pixel_size_um > 0 ? p->pixel_size_um : ts->pixel_size_um;
    return 0;
}

int uhpc_stitch_try_layouts(const uhpc_tileset *ts, const uhpc_stitch_layout *lay,
                            const uhpc_stitch_params *p, char *out, size_t outlen)
{
    out[0] = 0;
    if (!ts->rows || !ts->cols || ts->n != (size_t)ts->rows * (size_t)ts->cols)
        return 0;
    /* the files in acquisition order */
    const char **paths = malloc(ts->n * sizeof *paths);
    if (!paths)
        return uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory");
    for (size_t i = 0; i < ts->n; i++)
        paths[ts->tile[i].index] = ts->tile[i].path;
    size_t len = 0, best = 0;
    for (int o = 0; o < 4; o++)
        for (int c = 0; c < 4; c++) {
            uhpc_stitch_layout l = *lay;
            l.order = (uhpc_stitch_order)o;
            l.start = (uhpc_stitch_corner)c;
            if (l.order == lay->order && l.start == lay->start)
                continue;
            uhpc_tileset t2;
            uhpc_stitch_result r2;
            memset(&r2, 0, sizeof r2);
            if (uhpc_tileset_from_paths(&t2, &l, paths, ts->n)) {
                uhpc_error_clear();
                continue;
            }
            int ok = uhpc_stitch_register(&t2, p, &r2) == 0;
            size_t acc = 0;
            for (size_t k = 0; ok && k < r2.nlinks; k++)
                acc += r2.link[k].status != UHPC_LINK_REJECTED;
            if (ok && r2.nlinks && (double)acc > p->min_accepted * (double)r2.nlinks &&
                acc >= best) {
                if (acc > best)
                    len = 0, out[0] = 0; /* keep only the best layouts */
                best = acc;
                int k = snprintf(out + len, outlen - len, "%s--order %s --start %s (%zu of %zu)",
                                 len ? ", " : "", uhpc_stitch_order_name(l.order),
                                 uhpc_stitch_corner_name(l.start), acc, r2.nlinks);
                if (k > 0)
                    len = len + (size_t)k < outlen ? len + (size_t)k : outlen - 1;
            }
            uhpc_error_clear();
            uhpc_stitch_result_free(&r2);
            uhpc_tileset_free(&t2);
        }
    free(paths);
    return 0;
}

void uhpc_stitch_suggest_layouts(const uhpc_tileset *ts, const uhpc_stitch_layout *lay,
                                 const uhpc_stitch_params *p)
{
    char msg[2048], best[1024];
    snprintf(msg, sizeof msg, "%s", uhpc_error_message());
    int code = uhpc_error_code(), q = uhpc_quiet;
    uhpc_quiet = 1; /* the trial registrations show no progress */
    int rc = uhpc_stitch_try_layouts(ts, lay, p, best, sizeof best);
    uhpc_quiet = q;
    uhpc_error_clear();
    if (rc)
        best[0] = 0;
    uhpc_error_set(code, "%s; %s%s", msg,
                   best[0] ? "the pairs correlate with "
                           : "no other order or start corner "
                             "correlates better",
                   best);
}
