/* uhpc imaging: BSE-SEM image segmentation into pore / aggregate / matrix / clinker and the
 * relative clinker content of the binder (paper Section 3.2, Eq. 1).
 *
 * Every step of the pipeline is usable on its own:
 *   uhpc_image_read()        8/16-bit grey TIFF (striped, tiled, BigTIFF, any page), JPEG, PNG,
 *                            BMP
 *   uhpc_nlm()               non-local means (FIJI "Non-local Means Denoise" semantics or IPOL)
 *   uhpc_bandpass()          FFT band-pass with ImageJ "Bandpass Filter" semantics
 *   uhpc_quantize()          autoscale with saturation to integer grey levels
 *   uhpc_kmeans_hist()       globally optimal 1-D k-means on a histogram (exact, deterministic)
 *   uhpc_particles_find()    8-connected particle analysis
 *   uhpc_segment()           the whole pipeline, uhpc_segment_write() its output folder
 * All functions return 0 / -1 and set the error message (core.h). */
#ifndef UHPC_IMAGING_H
#define UHPC_IMAGING_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- device selection (the CUDA path plugs in behind these functions) ---- */
typedef enum { UHPC_DEVICE_CPU = 0, UHPC_DEVICE_GPU = 1, UHPC_DEVICE_AUTO = 2 } uhpc_device;
int uhpc_device_parse(const char *s, uhpc_device *d); /* "cpu" | "gpu" | "auto" */
const char *uhpc_device_name(uhpc_device d);
/* Resolve a request for step `what` ("nlm", "bandpass"): AUTO -> the best available, GPU without a
 * GPU implementation -> UHPC_EINVAL naming the step. */
int uhpc_device_resolve(uhpc_device req, const char *what, uhpc_device *out);
/* CUDA implementations (imaging/cuda/imaging_gpu.cu; imaging/gpu_stub.c without CUDA). The NLM
 * takes resolved parameters (uhpc_nlm_resolve). */
int uhpc_imaging_gpu_available(void);
/* Start creating the CUDA context and the cuFFT plans for a width x height band-pass in a
 * background thread, so that it overlaps reading the image (no-op without CUDA or a device).
 * uhpc_imaging_gpu_warmup_wait() joins it and returns the seconds the thread took (0 when none was
 * started); every GPU entry point joins it first. */
void uhpc_imaging_gpu_warmup(size_t width, size_t height);
double uhpc_imaging_gpu_warmup_wait(void);

/* ---- images ---- */
typedef struct {
    size_t width, height;
    int bits;             /* 8 or 16: grey values lie in 0 .. 2^bits - 1 */
    float *data;          /* row-major, width * height values in the source's grey units */
    double pixel_size_um; /* 0 when unknown */
    /* as read (uhpc_image_read): where the pixel size came from ("fei", "zeiss", "resolution",
     * "imagej" or ""), a dpi-only resolution not taken as a pixel size (0: none), the page */
    char pixel_size_source[12];
    double dpi;
    int page;
} uhpc_image;

typedef struct {
    size_t width, height;
    int bits;
    /* from the SEM vendor tags (FEI/Thermo Fisher 34680/34682, Zeiss 34118), else the resolution
     * tags (TIFF, PNG pHYs, JPEG JFIF density); 0 when unknown */
    double pixel_size_um;
    char pixel_size_source[12]; /* "fei", "zeiss", "resolution", "imagej" or "" */
    /* a resolution in dots per inch below 2540 dpi (pixels above 10 um): the print or screen
     * setting of image software, not a pixel size, so not used; 0 when none */
    double dpi;
    char format[8]; /* "tiff", "jpeg", "png", "bmp" */
    int pages;      /* TIFF directories (1 for other formats) */
    int page;       /* the page described */
} uhpc_image_info;

int uhpc_image_alloc(uhpc_image *img, size_t width, size_t height, int bits);
void uhpc_image_free(uhpc_image *img);
/* Header only: size, depth, pixel size; rejects colour, float and unsupported depths. */
int uhpc_image_probe(const char *path, uhpc_image_info *info);
int uhpc_image_read(const char *path, uhpc_image *img);
/* The same for page `page` (0 = the first) of a multi-page TIFF; other formats have page 0 only.
 * A page beyond the file is UHPC_ERANGE naming the number of pages. */
int uhpc_image_probe_page(const char *path, int page, uhpc_image_info *info);
int uhpc_image_read_page(const char *path, int page, uhpc_image *img);
/* Grey TIFF of img->bits (values rounded and clamped), with the pixel size tags when known. */
int uhpc_image_write_tiff(const char *path, const uhpc_image *img);
/* 32-bit floating-point grey TIFF of img->data as is (intermediate images), with the pixel size
 * tags when known; atomic. */
int uhpc_image_write_tiff_float(const char *path, const uhpc_image *img);
/* 8-bit label TIFF (deflate compressed; BigTIFF when large), atomic. */
int uhpc_labels_write_tiff(const char *path, const uint8_t *labels, size_t width, size_t height,
                           double pixel_size_um);
/* 8-bit label TIFF reader (for tests and downstream tools). */
int uhpc_labels_read_tiff(const char *path, uint8_t **labels, size_t *width, size_t *height);

/* ---- step 1: non-local means ---- */
typedef enum { UHPC_NLM_FIJI = 0, UHPC_NLM_IPOL = 1 } uhpc_nlm_mode;
typedef struct {
    double sigma;       /* noise standard deviation in the image's grey units, > 0 */
    double smoothing;   /* smoothing factor (FIJI): multiplies sigma for the table, h and offset */
    uhpc_nlm_mode mode; /* weight formula */
    int patch_radius;   /* -1: from the sigma table */
    int search_radius;  /* -1: from the sigma table */
    double h;           /* <= 0: table factor * sigma * smoothing */
    /* FIJI mode: patch distance over the 2n x 2n box x-n+1..x+n (FIJI's summed-area-table
     * corners), weights rounded to multiples of 1/1000; IPOL mode: the (2n+1)^2 box centred on the
     * pixel, exact exponential weights. */
    uhpc_device device;
} uhpc_nlm_params;

void uhpc_nlm_defaults(uhpc_nlm_params *p);
/* Fill patch_radius, search_radius and h from sigma (the IPOL grey-level table, indexed by sigma
 * scaled to 8-bit units) where they are unset. */
int uhpc_nlm_resolve(uhpc_nlm_params *p, int bits);
/* in and out may not alias; out is allocated (float, same size). */
int uhpc_nlm(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *p);
int uhpc_nlm_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *p);
/* Immerkaer (1996) fast noise variance estimate; needs width, height >= 3. */
int uhpc_noise_sigma_immerkaer(const uhpc_image *img, double *sigma);
/* Smallest mirror index helper shared with the tests: symmetric reflection with period 2n. */
static inline long uhpc_reflect(long i, long n)
{
    long p = 2 * n;
    i %= p;
    if (i < 0)
        i += p;
    return i < n ? i : p - 1 - i;
}

/* ---- step 2: band-pass ---- */
typedef struct {
    double filter_large;   /* px: structures larger than this are removed (default 5000) */
    double filter_small;   /* px: structures smaller than this are removed (default 3) */
    int autoscale;         /* stretch the result to the full grey range (default 1) */
    double saturation_pct; /* total saturated percentage, half per tail (default 1 = 0.5 % each) */
    uhpc_device device;
} uhpc_bandpass_params;

void uhpc_bandpass_defaults(uhpc_bandpass_params *p);
/* ImageJ's padded size: the smallest power of two >= 1.5 max(width, height). */
size_t uhpc_bandpass_pad_size(size_t width, size_t height);
/* Bytes of the FFT work buffer for a width x height image. */
size_t uhpc_bandpass_work_bytes(size_t width, size_t height);
/* Filtered float image (no scaling); out may be in (in place) or a fresh image. */
int uhpc_bandpass(const uhpc_image *in, uhpc_image *out, const uhpc_bandpass_params *p);
int uhpc_bandpass_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_bandpass_params *p);
/* Convert to integer grey levels 0 .. 2^bits - 1: with autoscale, the range between the
 * saturation_pct/2 percentiles is stretched to the full range (ImageJ stretchHistogram +
 * convertToByte/Short(true)); without, values are rounded and clamped. */
int uhpc_quantize(const uhpc_image *in, uint16_t *q, int bits, int autoscale, double saturation_pct,
                  double *lo, double *hi);
/* The same on the GPU: identical output (the same float and double operations, the same
 * 2^20-bin percentile histogram, no fused multiply-add). */
int uhpc_quantize_gpu(const uhpc_image *in, uint16_t *q, int bits, int autoscale,
                      double saturation_pct, double *lo, double *hi);

/* ---- step 3: exact 1-D k-means ---- */
#define UHPC_KMEANS_MAX 16
typedef struct {
    int k;
    double center[UHPC_KMEANS_MAX];  /* ascending */
    uint32_t first[UHPC_KMEANS_MAX]; /* first grey level of cluster j (first[0] = 0) */
    uint32_t last[UHPC_KMEANS_MAX];  /* last grey level of cluster j */
    uint64_t count[UHPC_KMEANS_MAX]; /* pixels per cluster */
    double sse;                      /* within-cluster sum of squares */
} uhpc_kmeans1d;
/* Globally optimal k-means of the values 0..nbins-1 weighted by hist[] (dynamic programming with
 * the divide-and-conquer optimisation). Needs at least k occupied bins. */
int uhpc_kmeans_hist(const uint64_t *hist, size_t nbins, int k, uhpc_kmeans1d *res);

/* ---- step 4: particle analysis ---- */
typedef struct {
    uint8_t phase;
    uint64_t area;           /* pixels */
    double cx, cy;           /* centroid, px */
    uint32_t x0, y0, x1, y1; /* inclusive bounding box */
} uhpc_particle;

typedef struct {
    uhpc_particle *p; /* components in raster order of their first pixel */
    size_t n;
    uint32_t *map; /* per-pixel component index (only with keep_map) */
} uhpc_particle_set;

/* 8-connected components of equal label. */
int uhpc_particles_find(const uint8_t *labels, size_t width, size_t height, uhpc_particle_set *ps,
                        int keep_map);
/* The same on the GPU (union-find label equivalence, Playne & Hawick 2018): identical numbering
 * and records. */
int uhpc_particles_find_gpu(const uint8_t *labels, size_t width, size_t height,
                            uhpc_particle_set *ps, int keep_map);
void uhpc_particles_free(uhpc_particle_set *ps);
/* Shape measures of FIJI's Analyze Particles, from the outer pixel-edge outline (holes not
 * included) traced with 8-connectivity */
typedef struct {
    double perimeter;   /* px: ImageJ's traced perimeter (sides minus (2 - sqrt 2) per corner) */
    double circularity; /* 4 pi area / perimeter^2, at most 1 */
    double feret,
        min_feret;       /* px: largest vertex distance, smallest caliper width of the outline */
    double aspect_ratio; /* major / minor axis of the ellipse of equal second moments */
    int on_edge;         /* touches the image border */
} uhpc_particle_shape;
/* out[i] for each particle of ps, which must be components of labels (8-connected, equal
 * label; e.g. the kept particles of uhpc_segment after the small ones became matrix). */
int uhpc_particles_shape(const uint8_t *labels, size_t width, size_t height,
                         const uhpc_particle_set *ps, uhpc_particle_shape *out);

/* ---- the pipeline ---- */
enum { UHPC_SEG_PORE = 0, UHPC_SEG_AGGREGATE = 1, UHPC_SEG_MATRIX = 2, UHPC_SEG_CLINKER = 3 };
#define UHPC_SEG_NPHASES 4
/* label of pixels outside the analysed area (mask, ROI, excluded value, uncovered mosaic) */
#define UHPC_SEG_EXCLUDED 255
/* the paper's settings for its 8000 x 8000 px 8-bit mosaics (Section 3.2) */
#define UHPC_SEG_PAPER_SIGMA 20.0
#define UHPC_SEG_PAPER_LARGE 5000.0
#define UHPC_SEG_PAPER_SMALL 3.0
/* default large band-pass limit as a fraction of the longer image side: 5000 of 8000 px */
#define UHPC_SEG_LARGE_FRACTION 0.625
/* intermediate images kept for uhpc_segment_write (bit flags of uhpc_segment_params.save) */
enum {
    UHPC_SEG_SAVE_DENOISED = 1,   /* denoised.tif: NLM output, float */
    UHPC_SEG_SAVE_BANDPASSED = 2, /* bandpassed.tif: band-pass output before autoscale, float */
    UHPC_SEG_SAVE_QUANTIZED = 4   /* quantized.tif: the autoscaled grey levels k-means sees */
};
#define UHPC_SEG_MAX_WARNINGS 16
extern const char *const uhpc_seg_phase_names[UHPC_SEG_NPHASES]; /* "pore", "aggregate", ... */

typedef struct {
    int do_nlm;
    int sigma_auto; /* estimate sigma (Immerkaer) instead of nlm.sigma */
    /* nlm.sigma == 0 (the default): UHPC_SEG_PAPER_SIGMA grey levels of an 8-bit image scaled to
     * the image's depth (x 257 in 16-bit); > 0: in the image's own grey units */
    uhpc_nlm_params nlm;
    int do_bandpass;
    /* bandpass.filter_large == 0 (the default): large_fraction x the longer image side */
    uhpc_bandpass_params bandpass;
    double large_fraction; /* default UHPC_SEG_LARGE_FRACTION */
    /* analysed area: a pixel counts when mask[i] != 0 (NULL: all), it lies in the roi (w == 0:
     * whole image) and, with exclude_value_set, its input value differs from exclude_value.
     * Excluded pixels are filled with the mean of the analysed ones before filtering and get
     * label UHPC_SEG_EXCLUDED; fractions, x, autoscale and k-means use the analysed pixels only */
    const uint8_t *mask;
    long roi[4]; /* x, y, w, h */
    int exclude_value_set;
    double exclude_value;
    int no_aggregate; /* material without aggregate (cement paste): an aggregate cluster warns */
    int save;         /* UHPC_SEG_SAVE_* flags */
    int clusters;     /* k (default 4) */
    uint8_t phase_of[UHPC_KMEANS_MAX]; /* phase of each cluster, darkest first */
    double min_particle_px;            /* default 10 */
    /* particles listed and in the size statistics (they keep their phase in the fractions):
     * not those touching the image border with exclude_edges (FIJI "Exclude on edges"), not
     * those larger than max_particle_px (> 0; FIJI's size range) */
    int exclude_edges;
    double max_particle_px;
    double max_particle_um2; /* > 0: overrides max_particle_px (needs the pixel size) */
    double min_particle_um2; /* > 0: overrides min_particle_px (needs pixel size) */
    double pixel_size_um;    /* > 0: overrides the image's pixel size */
    size_t memory_budget;    /* bytes; 0: uhpc_memory_default_budget() */
    int threads;             /* 0: all cores */
    int png_level;           /* zlib level of overlay.png, 0..9 (default 1) */
    /* called as each step starts ("sigma", "nlm", "band-pass", "quantize", "k-means",
     * "particles"; NULL: none), for progress lines of long runs */
    void (*on_step)(void *ctx, const char *step);
    void *on_step_ctx;
} uhpc_segment_params;
/* smallest image side uhpc_segment accepts without NLM (with NLM: the NLM patch, 2 n + 1) */
#define UHPC_SEG_MIN_SIDE 3

typedef struct {
    uint64_t count;
    double mean_equiv_diameter_px;
    double d10, d50, d90; /* equivalent-diameter quantiles, px */
    uint64_t area_px;
    double mean_circularity, mean_feret_px, mean_aspect_ratio;
} uhpc_phase_particles;

enum {
    UHPC_SEG_T_SIGMA,
    UHPC_SEG_T_NLM,
    UHPC_SEG_T_BANDPASS,
    UHPC_SEG_T_QUANTIZE,
    UHPC_SEG_T_KMEANS,
    UHPC_SEG_T_PARTICLES,
    UHPC_SEG_T_UPLOAD, /* GPU pipeline: the image to the device (downloads count in their step) */
    UHPC_SEG_NTIMES
};
extern const char *const uhpc_seg_time_names[UHPC_SEG_NTIMES];

typedef struct {
    size_t width, height;
    int bits;
    double pixel_size_um; /* 0 unknown */
    double sigma;         /* effective NLM sigma */
    uhpc_nlm_params nlm;  /* effective (resolved) NLM parameters */
    size_t pad_size;      /* band-pass FFT size */
    uhpc_kmeans1d km;
    double lo, hi;          /* autoscale range mapped to 0 .. 2^bits-1 */
    double min_particle_px; /* effective */
    double area_fraction[UHPC_SEG_NPHASES];
    double clinker_ratio; /* Eq. 1 */
    uhpc_phase_particles particles[UHPC_SEG_NPHASES];
    uint64_t dropped_px;  /* pixels of particles below the minimum, counted as matrix */
    uint64_t analysed_px; /* pixels inside the analysed area (all without a mask) */
    double filter_large, filter_small; /* effective band-pass limits, px */
    /* phase sanity checks and parameter warnings, each with its numbers and a remedy */
    char warning[UHPC_SEG_MAX_WARNINGS][512];
    int nwarnings;
    uhpc_image denoised, bandpassed; /* kept with UHPC_SEG_SAVE_* (else data == NULL) */
    double timings_s[UHPC_SEG_NTIMES];
    uhpc_device device; /* where the steps ran: GPU = the device-resident pipeline */
    /* wall times outside uhpc_segment (filled by the caller and uhpc_segment_write; 0 = not
     * measured): image read, CUDA context + cuFFT plans (in a thread overlapping the read), the
     * wait for that thread after the read, and writing each output file */
    double read_s, gpu_init_s, gpu_wait_s;
    char pixel_size_source[12]; /* "option" (pixel_size_um given), else the image's */
    int page;                   /* the image's page */
    double write_s[4];          /* labels.tif, overlay.png, histogram.png, particles.csv */
    uint8_t *labels;            /* final phase per pixel (after particle filter) */
    uint16_t *grey;             /* quantised band-passed image */
    uint64_t *hist;             /* histogram of grey, nbins entries */
    size_t nbins;
    uhpc_particle_set ps;        /* kept particles of every phase (no map) */
    uhpc_particle_shape *shape;  /* shape[i] of ps.p[i] */
    uint64_t unlisted_particles; /* kept but left out of the list: on the edge or too large */
} uhpc_segment_result;

void uhpc_segment_defaults(uhpc_segment_params *p);
/* The paper's exact settings: sigma 20 grey levels, band-pass 3:5000 px whatever the image. */
void uhpc_segment_paper(uhpc_segment_params *p);
/* Default phases for k clusters: 2 = matrix, clinker; 3 = pore, matrix, clinker; >= 4 = pore,
 * aggregate (k - 3 clusters), matrix, clinker. */
void uhpc_segment_default_phases(int k, uint8_t *phase_of);
/* Parse "pore,aggregate,matrix,clinker"; the count must equal k. */
int uhpc_segment_parse_phases(const char *s, int k, uint8_t *phase_of);
/* Peak bytes uhpc_segment() needs for a width x height image. */
size_t uhpc_segment_memory_estimate(size_t width, size_t height, const uhpc_segment_params *p);
/* 80 % of physical memory, or UHPC_MEMORY_BUDGET (bytes, or with K/M/G suffix) when set. */
size_t uhpc_memory_default_budget(void);
int uhpc_parse_size(const char *s, size_t *bytes);
/* Check an image size against the budget; the error names `path` and the memory needed. */
int uhpc_segment_check_memory(const char *path, size_t width, size_t height,
                              const uhpc_segment_params *p);

int uhpc_segment(const uhpc_image *img, const uhpc_segment_params *p, uhpc_segment_result *r);
void uhpc_segment_result_free(uhpc_segment_result *r);
/* segment.json, labels.tif, overlay.png, histogram.png, particles.csv into dir (must exist). Each
 * file is written atomically; the names written are appended to `written` (may be NULL). */
typedef struct {
    char (*path)[4096];
    size_t n, cap;
} uhpc_pathlist;
int uhpc_segment_write(const char *dir, const char *image_path, const uhpc_image *img,
                       const uhpc_segment_params *p, uhpc_segment_result *r,
                       uhpc_pathlist *written);
/* JSON text of segment.json (caller frees). */
char *uhpc_segment_json(const char *image_path, const uhpc_segment_params *p,
                        const uhpc_segment_result *r);
int uhpc_pathlist_add(uhpc_pathlist *l, const char *path);
void uhpc_pathlist_free(uhpc_pathlist *l);

/* Overlay (false colour over grey, box-downscaled so the longer side is <= max_side) as PNG. */
int uhpc_write_overlay_png(const char *path, const uhpc_image *img, const uint8_t *labels,
                           size_t max_side, int zlib_level);
/* Histogram with cluster boundaries and centres marked (cairo). */
int uhpc_write_histogram_png(const char *path, const uint64_t *hist, size_t nbins,
                             const uhpc_kmeans1d *km, const uint8_t *phase_of);

/* ---- synthetic test images ---- */
typedef struct {
    size_t width, height;
    uint64_t seed;
    int bits;                        /* 8 or 16 */
    double level[UHPC_SEG_NPHASES];  /* grey level of each phase (8-bit units) */
    double target[UHPC_SEG_NPHASES]; /* wanted area fractions of pore, aggregate, clinker */
    double scale;       /* feature size multiplier (default 1.5: aggregate radius 18..45 px) */
    double noise_sigma; /* Gaussian noise, 8-bit units */
    double gradient;    /* peak-to-peak smooth brightness gradient, 8-bit units */
} uhpc_synthetic_params;

void uhpc_synthetic_defaults(uhpc_synthetic_params *p);
/* Image with known phases; truth (width*height, may be NULL) receives the phase of each pixel and
 * fraction[] the exact area fractions of the truth map. */
int uhpc_image_synthetic(const uhpc_synthetic_params *p, uhpc_image *img, uint8_t *truth,
                         double fraction[UHPC_SEG_NPHASES]);

/* clang-format off */
/* ==== stitch: tile grids into one large-area mosaic ====================================
 * The paper fuses ~1 mm BSE fields, acquired in a serpentine with 20 % overlap in x and y, into one
 * 8000 x 8000 px image with FIJI's Grid/Collection stitching (its ref. [28], Preibisch et al.
 * 2009) before segmenting (Section 3.2). Steps, each callable on its own:
 *   uhpc_tileset_from_dir() / _from_config()  tiles + layout or FIJI TileConfiguration.txt
 *   uhpc_stitch_register()   phase correlation of neighbouring overlaps, peaks checked by NCC
 *   uhpc_stitch_place()      global least squares, iterative removal of bad links
 *   uhpc_stitch_fuse_tiff()  blended, tiled BigTIFF written band by band
 *   uhpc_stitch_mosaic_to_image()  all of it into memory (for uhpc segment)
 * Coordinates: x to the right, y down, pixels; a tile's position is that of its top-left pixel. */
/* clang-format on */
typedef enum {
    UHPC_STITCH_ROW_BY_ROW = 0,
    UHPC_STITCH_COLUMN_BY_COLUMN = 1,
    UHPC_STITCH_SNAKE_ROWS = 2,   /* serpentine, rows alternate direction */
    UHPC_STITCH_SNAKE_COLUMNS = 3 /* serpentine, columns alternate direction */
} uhpc_stitch_order;
typedef enum {
    UHPC_STITCH_TOP_LEFT = 0,
    UHPC_STITCH_TOP_RIGHT = 1,
    UHPC_STITCH_BOTTOM_LEFT = 2,
    UHPC_STITCH_BOTTOM_RIGHT = 3
} uhpc_stitch_corner;

typedef struct {
    int rows, cols;
    uhpc_stitch_order order;
    uhpc_stitch_corner start;    /* corner of the first tile */
    double overlap_x, overlap_y; /* fraction of the tile width / height (default 0.2) */
} uhpc_stitch_layout;

typedef struct {
    char path[4096];
    int index;     /* acquisition index (file order / TileConfiguration line order), 0-based */
    int row, col;  /* grid cell; -1 for TileConfiguration input */
    double x0, y0; /* approximate position from the layout or the configuration, px */
} uhpc_stitch_tile;

/* Tiles in canonical order: grid input row-major by cell (so that the acquisition order does not
 * change the result), configuration input in file order. */
typedef struct {
    uhpc_stitch_tile *tile;
    size_t n;
    size_t width, height; /* common tile size */
    int bits;
    double pixel_size_um; /* common pixel size from the tiles, 0 unknown or unequal */
    int rows, cols;       /* grid input; 0 for configuration input */
    char source[4096];    /* directory or configuration file (for messages and stitch.json) */
} uhpc_tileset;

void uhpc_stitch_layout_defaults(uhpc_stitch_layout *l);
int uhpc_stitch_parse_grid(const char *s, int *rows, int *cols); /* "7x7" */
/* "row" | "column" | "snake-row" | "snake-column" (also "row-by-row", "serpentine", ...) */
int uhpc_stitch_parse_order(const char *s, uhpc_stitch_order *o);
int uhpc_stitch_parse_corner(const char *s, uhpc_stitch_corner *c); /* "top-left", "tl", ... */
const char *uhpc_stitch_order_name(uhpc_stitch_order o);
const char *uhpc_stitch_corner_name(uhpc_stitch_corner c);
/* Grid cell of the k-th acquired tile. */
void uhpc_stitch_grid_cell(const uhpc_stitch_layout *l, int k, int *row, int *col);
/* n = rows * cols paths in acquisition order; every tile is probed (exists, readable, grey 8/16
 * bit, equal size) before anything is returned. */
int uhpc_tileset_from_paths(uhpc_tileset *ts, const uhpc_stitch_layout *l, const char *const *paths,
                            size_t n);
/* All images of dir in natural name order (tile_2 before tile_10), or, with pattern, the files
 * pattern(first_index + k) where "{i}", "{ii}", "{iii}"... is the zero-padded index (FIJI). */
int uhpc_tileset_from_dir(uhpc_tileset *ts, const uhpc_stitch_layout *l, const char *dir,
                          const char *pattern, int first_index);
/* FIJI TileConfiguration.txt ("dim = 2", lines "file; ; (x, y)"), file names relative to the
 * configuration's directory. */
int uhpc_tileset_from_config(uhpc_tileset *ts, const char *config_path);
void uhpc_tileset_free(uhpc_tileset *ts);

typedef enum {
    UHPC_BLEND_FIJI = 0,   /* FIJI "Linear Blending": cosine of the product of border ramps */
    UHPC_BLEND_LINEAR = 1, /* product of linear border ramps */
    UHPC_BLEND_AVERAGE = 2 /* plain average of the covering tiles */
} uhpc_stitch_blend;

typedef struct {
    double threshold;     /* links with NCC below are rejected (FIJI regression threshold 0.3) */
    int peaks;            /* phase-correlation peaks checked by NCC (FIJI default 5) */
    int subpixel;         /* quadratic fit of the NCC around the best integer shift (1) */
    double min_overlap;   /* compare pairs whose approximate overlap is >= this fraction of the
                           * tile area (0.05: grid edge neighbours, not 20 % corners) */
    double max_shift;     /* px: largest distance of a shift from the approximate offset;
                           * 0 (default): the narrow side of the approximate overlap; < 0: any */
    double rel_threshold; /* drop the worst link while max > rel * mean residual (and > 0.95 px),
                           * FIJI "max/avg displacement threshold" 2.5 */
    double abs_threshold; /* ... or while the mean residual > abs (FIJI 3.5 px) */
    uhpc_stitch_blend blend;
    double blend_fraction; /* FIJI fractionBlended: ramps over fraction/2 of the tile size (0.2) */
    int interpolate;       /* 1: bilinear at sub-pixel positions; 0: positions rounded */
    long crop[4];          /* x, y, w, h in mosaic pixels; w == 0: no crop */
    double pixel_size_um;  /* > 0: overrides the tiles' pixel size */
    /* -1 (default): classic TIFF in strips (plain ImageJ opens it) up to 3.5e9 bytes of pixels,
     * tiled BigTIFF above; 1: tiled BigTIFF; 0: classic in strips (refused above 4 GiB) */
    int bigtiff;
    size_t tiff_tile;    /* fusion band height = BigTIFF tile edge (multiple of 16, default 512) */
    double min_accepted; /* fail (UHPC_EINVAL) when fewer than this fraction of the compared
                          * pairs correlate: the layout is wrong (default 0.5; 0 disables) */
    int threads;         /* 0: all cores */
} uhpc_stitch_params;

typedef enum {
    UHPC_LINK_OK = 0,       /* used in the final placement */
    UHPC_LINK_REJECTED = 1, /* correlation below threshold, too small overlap or no peak */
    UHPC_LINK_DROPPED = 2   /* removed by the global optimisation (residual too large) */
} uhpc_stitch_link_status;

typedef struct {
    size_t a, b;       /* tile indices (canonical order), a < b */
    double nominal[2]; /* approximate offset position(b) - position(a), px */
    double shift[2];   /* measured offset, px (NAN when no candidate) */
    double r;          /* NCC at the chosen integer shift */
    double r_phase;    /* phase-correlation peak height of the chosen candidate */
    int peak_rank;     /* which phase-correlation peak won (0 = highest) */
    size_t overlap_px; /* pixels of the overlap the NCC was computed over */
    uhpc_stitch_link_status status;
    int drop_round;          /* optimisation round that dropped it (1-based), 0 otherwise */
    double residual;         /* |p_b - p_a - shift| in the final placement (NAN if not used) */
    double residual_dropped; /* the residual that got it dropped */
} uhpc_stitch_link;

enum {
    UHPC_STITCH_T_PROBE,
    UHPC_STITCH_T_REGISTER,
    UHPC_STITCH_T_PLACE,
    UHPC_STITCH_T_FUSE,
    UHPC_STITCH_NTIMES
};
extern const char *const uhpc_stitch_time_names[UHPC_STITCH_NTIMES];

typedef struct {
    size_t n;
    double *x, *y;         /* final positions in mosaic.tif pixels (after the crop) */
    int *component;        /* connected component of accepted links (0 = largest) */
    int *placed_by_layout; /* 1: outside the largest group of linked tiles (e.g. a featureless
                            * tile), positioned from the layout offsets to its neighbours */
    uhpc_stitch_link *link;
    size_t nlinks;
    size_t nrejected, ndropped;
    int ncomponents;
    int rounds;                         /* optimisation rounds */
    double residual_mean, residual_max; /* over the accepted links, px */
    size_t full_width, full_height;     /* bounding box of all placed tiles */
    long crop_x, crop_y;                /* crop origin inside the bounding box */
    size_t width, height;               /* mosaic size (after the crop) */
    int bits;
    double pixel_size_um;
    double timings_s[UHPC_STITCH_NTIMES];
    size_t peak_bytes[UHPC_STITCH_NTIMES]; /* largest working set the step allocated */
    int layout_suspect; /* uhpc_stitch_place failed: too few pairs correlate for the layout */
} uhpc_stitch_result;

void uhpc_stitch_defaults(uhpc_stitch_params *p);
/* Pairwise registration of every overlapping pair: fills r->link. Tiles are read once each and
 * kept only while a pending pair needs them. */
int uhpc_stitch_register(const uhpc_tileset *ts, const uhpc_stitch_params *p,
                         uhpc_stitch_result *r);
/* One pair: b's offset relative to a, with `nominal` the approximate offset. Fills shift, r,
 * r_phase, peak_rank, overlap_px and status (OK or REJECTED). */
int uhpc_stitch_pair(const uhpc_image *a, const uhpc_image *b, const double nominal[2],
                     const uhpc_stitch_params *p, uhpc_stitch_link *link);
/* Global placement over the tile graph (x0/y0: approximate positions, n tiles) with FIJI's
 * iterative removal of bad links; links are updated (status, residual), x/y receive positions in
 * the frame of the approximate ones, placed_by_layout / component may be NULL. */
int uhpc_stitch_solve(size_t n, const double *x0, const double *y0, uhpc_stitch_link *links,
                      size_t nlinks, const uhpc_stitch_params *p, double *x, double *y,
                      int *component, int *placed_by_layout, int *ncomponents, int *rounds);
/* After uhpc_stitch_place failed with r->layout_suspect on a grid set made with layout lay:
 * register the same files under every other order and start corner and write the layouts whose
 * pairs correlate best (above p->min_accepted) into out, e.g. "--order snake-row --start top-left
 * (12 of 12)"; empty when none does. Costs one registration per layout (15). */
int uhpc_stitch_try_layouts(const uhpc_tileset *ts, const uhpc_stitch_layout *lay,
                            const uhpc_stitch_params *p, char *out, size_t outlen);
/* The same, appended to the current error message (the CLI's answer to a suspect layout). */
void uhpc_stitch_suggest_layouts(const uhpc_tileset *ts, const uhpc_stitch_layout *lay,
                                 const uhpc_stitch_params *p);
/* uhpc_stitch_solve on a registered set, then the mosaic geometry and the crop. */
int uhpc_stitch_place(const uhpc_tileset *ts, const uhpc_stitch_params *p, uhpc_stitch_result *r);
/* Blended mosaic as a TIFF (strips or tiled BigTIFF, see bigtiff) with the pixel size tags,
 * written atomically in bands of p->tiff_tile rows; holds one band and the tiles crossing it. */
int uhpc_stitch_fuse_tiff(const char *path, const uhpc_tileset *ts, const uhpc_stitch_params *p,
                          uhpc_stitch_result *r);
/* The same mosaic in memory (out allocated; bits and pixel size of the tiles). */
int uhpc_stitch_fuse_image(const uhpc_tileset *ts, const uhpc_stitch_params *p,
                           uhpc_stitch_result *r, uhpc_image *out);
/* mask (r->width * r->height) = 1 where at least one tile covers the mosaic pixel, 0 where the
 * fusion leaves the uncovered value 0 (the border of a jittered grid). */
void uhpc_stitch_coverage(const uhpc_tileset *ts, const uhpc_stitch_result *r, uint8_t *mask);
/* The same as an 8-bit TIFF, 255 covered / 0 uncovered, written row by row (coverage.tif of
 * uhpc stitch: uhpc segment mosaic.tif --mask coverage.tif analyses the covered area only). */
int uhpc_stitch_write_coverage(const char *path, const uhpc_tileset *ts,
                               const uhpc_stitch_result *r);
/* register + place + fuse_image: what uhpc segment calls for a tile set. r may be NULL. */
int uhpc_stitch_mosaic_to_image(const uhpc_tileset *ts, const uhpc_stitch_params *p,
                                uhpc_image *out, uhpc_stitch_result *r);
/* Bytes the registration and the fusion need at most (tile cache + FFT + band). */
size_t uhpc_stitch_memory_estimate(const uhpc_tileset *ts, const uhpc_stitch_params *p);
/* stitch.json text (caller frees). */
char *uhpc_stitch_json(const uhpc_tileset *ts, const uhpc_stitch_params *p,
                       const uhpc_stitch_result *r);
/* mosaic.tif, stitch.json and TileConfiguration.registered.txt (FIJI format, mosaic.tif
 * coordinates) into dir (must exist), each atomic; names appended to written (may be NULL). */
int uhpc_stitch_write(const char *dir, const uhpc_tileset *ts, const uhpc_stitch_params *p,
                      uhpc_stitch_result *r, uhpc_pathlist *written);
void uhpc_stitch_result_free(uhpc_stitch_result *r);

#ifdef __cplusplus
}
#endif
#endif
