/* Reports end to end: every figure written, non-blank, with the expected pixel size; numbers in
 * the HTML equal those in the JSON; known values of a results.h5 fixture come out; a results
 * file missing a dataset gives an error naming it and leaves no output. */
#include "fixture.h"
#include "html.h"
#include "plot.h"
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/report.h"

#include <cairo.h>
#include <jansson.h>
#include <math.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* log axes label 1, 2, 5 x 10^k in one form: 500..2000 -> 5 x 10^2, 10^3, 2 x 10^3 */
static void log_tick_labels(void **state)
{
    (void)state;
    plogtick t[64];
    int n = plot_log_ticks(500, 2000, t, 64), nl = 0;
    int want_m[3] = {5, 1, 2}, want_k[3] = {2, 3, 3};
    for (int i = 0; i < n; i++) {
        if (t[i].exp == -9999)
            continue;
        assert_true(nl < 3);
        assert_int_equal(t[i].mant, want_m[nl]);
        assert_int_equal(t[i].exp, want_k[nl]);
        assert_true(fabs(t[i].v - want_m[nl] * pow(10, want_k[nl])) < 1e-9);
        nl++;
    }
    assert_int_equal(nl, 3);
    /* four decades: only the decades carry labels, all with mantissa 1 */
    n = plot_log_ticks(3, 40000, t, 64);
    nl = 0;
    for (int i = 0; i < n; i++)
        if (t[i].exp != -9999) {
            assert_int_equal(t[i].mant, 1);
            nl++;
        }
    assert_int_equal(nl, 4);
}

static void rm_rf(const char *dir)
{
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
}

/* PNG of exactly w x h (w == 0: at least min_w wide), with a real amount of non-white pixels */
static void check_png(const char *dir, const char *name, int w, int h, int min_w)
{
    char p[4200];
    snprintf(p, sizeof p, "%s/%s.png", dir, name);
    cairo_surface_t *s = cairo_image_surface_create_from_png(p);
    if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS)
        fail_msg("%s: not a readable PNG", p);
    int W = cairo_image_surface_get_width(s), H = cairo_image_surface_get_height(s);
    if (w)
        assert_int_equal(W, w);
    else
        assert_true(W >= min_w);
    assert_int_equal(H, h);
    cairo_surface_flush(s);
    const unsigned char *d = cairo_image_surface_get_data(s);
    int stride = cairo_image_surface_get_stride(s);
    long ink = 0, colour = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            uint32_t px = *(const uint32_t *)(d + (size_t)y * stride + 4 * (size_t)x);
            unsigned r = (px >> 16) & 255, g = (px >> 8) & 255, b = px & 255;
            if (r < 250 || g < 250 || b < 250)
                ink++;
            if (abs((int)r - (int)g) > 30 || abs((int)g - (int)b) > 30)
                colour++;
        }
    cairo_surface_destroy(s);
    /* axes and text alone are ~2-4 % of the area; data adds coloured pixels */
    if (ink < (long)W * H / 50 || colour < 200)
        fail_msg("%s: looks blank (%ld non-white, %ld coloured pixels of %d)", p, ink, colour,
                 W * H);
    snprintf(p, sizeof p, "%s/%s.svg", dir, name);
    char *svg;
    size_t n;
    assert_int_equal(uhpc_read_file(p, &svg, &n), 0);
    assert_non_null(strstr(svg, "<svg"));
    assert_true(n > 2000);
    free(svg);
}

/* Every <td data-key="path">text</td> in the HTML shows the JSON value at path (flags shown in
 * words carry data-flag instead), and the JSON
 * embedded in the HTML equals the JSON file. Returns the number of cells checked. */
static int check_html_json(const char *html_path, const char *json_path)
{
    char *h;
    size_t n;
    assert_int_equal(uhpc_read_file(html_path, &h, &n), 0);
    json_error_t je;
    json_t *root = json_load_file(json_path, 0, &je);
    if (!root)
        fail_msg("%s: %s", json_path, je.text);
    int cells = 0;
    for (const char *p = strstr(h, "data-key=\""); p; p = strstr(p + 1, "data-key=\"")) {
        const char *k0 = p + 10, *k1 = strchr(k0, '"');
        const char *v0 = strchr(k1, '>') + 1, *v1 = strstr(v0, "</td>");
        char key[512], val[128];
        snprintf(key, sizeof key, "%.*s", (int)(k1 - k0), k0);
        snprintf(val, sizeof val, "%.*s", (int)(v1 - v0), v0);
        /* walk the path */
        json_t *cur = root;
        char tmp[512];
        snprintf(tmp, sizeof tmp, "%s", key);
        for (char *sv = NULL, *tok = strtok_r(tmp, "/", &sv); tok && cur;
             tok = strtok_r(NULL, "/", &sv))
            cur = json_is_array(cur) ? json_array_get(cur, strtoul(tok, NULL, 10))
                                     : json_object_get(cur, tok);
        if (!strcmp(val, "n/a")) {
            if (cur && !json_is_null(cur))
                fail_msg("%s: HTML shows n/a, JSON has a value", key);
        } else {
            if (!json_is_number(cur))
                fail_msg("%s: HTML shows %s, JSON has no number", key, val);
            char *end;
            double hv = strtod(val, &end), jv = json_number_value(cur);
            if (*end || fabs(hv - jv) > 5e-6 * fabs(jv) + 1e-300)
                fail_msg("%s: HTML %s != JSON %.17g", key, val, jv);
        }
        cells++;
    }
    /* embedded copy */
    const char *s0 = strstr(h, "id=\"uhpc-data\">");
    assert_non_null(s0);
    s0 += strlen("id=\"uhpc-data\">");
    const char *s1 = strstr(s0, "</script>");
    json_t *emb = json_loadb(s0, (size_t)(s1 - s0), 0, &je);
    if (!emb)
        fail_msg("embedded JSON: %s", je.text);
    assert_true(json_equal(emb, root));
    json_decref(emb);
    json_decref(root);
    free(h);
    return cells;
}

static json_t *jget(json_t *root, const char *path)
{
    char tmp[512];
    snprintf(tmp, sizeof tmp, "%s", path);
    json_t *cur = root;
    for (char *sv = NULL, *tok = strtok_r(tmp, "/", &sv); tok && cur;
         tok = strtok_r(NULL, "/", &sv))
        cur = json_is_array(cur) ? json_array_get(cur, strtoul(tok, NULL, 10))
                                 : json_object_get(cur, tok);
    if (!cur)
        fail_msg("JSON has no %s", path);
    return cur;
}

static double jd(json_t *root, const char *path)
{
    return json_number_value(jget(root, path));
}

static void correlation_report(void **state)
{
    (void)state;
    char dir[4096], csv[4096], p[4200], q[4200];
    tu_path(dir, sizeof dir, "rep_corr");
    tu_path(csv, sizeof csv, "rep_corr_specimens.csv");
    rm_rf(dir);
    /* material A: log10 N = 1 + 10 x exactly (r = 1) plus one runout; B: uncorrelated */
    const char *text = "specimen,material,clinker_ratio,cycles_to_failure,runout\n"
                       "a1,A,0.1,100,0\na2,A,0.2,1000,0\na3,A,0.3,10000,0\na4,A,0.4,100000,0\n"
                       "a5,A,0.45,200000,1\n"
                       "b1,B,0.1,100,0\nb2,B,0.2,10000,0\nb3,B,0.3,10,0\nb4,B,0.4,10000,0\n"
                       "b5,B,0.5,100,0\n";
    assert_int_equal(uhpc_write_file_atomic(csv, text, strlen(text)), 0);
    uhpc_report_opts o;
    uhpc_report_opts_default(&o);
    o.quiet = 1;
    uhpc_error_clear();
    if (uhpc_report_correlation(csv, dir, &o))
        fail_msg("%s", uhpc_error_message());
    check_png(dir, "correlation", 800, 560, 0);
    snprintf(p, sizeof p, "%s/correlation.html", dir);
    snprintf(q, sizeof q, "%s/correlation.json", dir);
    assert_true(check_html_json(p, q) > 20);
    json_error_t je;
    json_t *r = json_load_file(q, 0, &je);
    assert_non_null(r);
    assert_string_equal(json_string_value(jget(r, "materials/0/material")), "A");
    assert_int_equal(json_integer_value(jget(r, "materials/0/n_failures")), 4);
    assert_int_equal(json_integer_value(jget(r, "materials/0/n_runouts")), 1);
    assert_true(fabs(jd(r, "materials/0/ols/slope") - 10) < 1e-9);
    assert_true(fabs(jd(r, "materials/0/ols/intercept") - 1) < 1e-9);
    assert_true(fabs(jd(r, "materials/0/pearson/r") - 1) < 1e-12);
    assert_true(fabs(jd(r, "materials/0/spearman/rho") - 1) < 1e-12);
    assert_true(json_is_object(jget(r, "materials/0/censored")));
    /* B: y = 2,4,1,4,2 as log10 N -> r = rho = 0, slope 0, p = 1 */
    assert_true(fabs(jd(r, "materials/1/pearson/r")) < 1e-12);
    assert_true(fabs(jd(r, "materials/1/spearman/rho")) < 1e-12);
    assert_true(fabs(jd(r, "materials/1/ols/slope")) < 1e-9);
    assert_true(fabs(jd(r, "materials/1/pearson/p") - 1) < 1e-9);
    assert_true(json_is_null(jget(r, "materials/1/censored")));
    /* n = 4 and 5 < 10: both warned; B also not significant */
    const char *w0 = json_string_value(jget(r, "materials/0/warnings/0"));
    assert_non_null(strstr(w0, "too small to conclude"));
    json_t *w1 = jget(r, "materials/1/warnings");
    int sig = 0;
    for (size_t i = 0; i < json_array_size(w1); i++)
        sig |= strstr(json_string_value(json_array_get(w1, i)), "not significant") != NULL;
    assert_true(sig);
    json_decref(r);
    snprintf(p, sizeof p, "%s/correlation.csv", dir);
    assert_true(uhpc_file_exists(p));
    snprintf(p, sizeof p, "%s/correlation_band.csv", dir);
    assert_true(uhpc_file_exists(p));

    /* bad input: a clinker ratio out of range -> error naming line and column, no output */
    char dir2[4096];
    tu_path(dir2, sizeof dir2, "rep_corr_bad");
    rm_rf(dir2);
    const char *bad = "specimen,material,clinker_ratio,cycles_to_failure\ns1,A,0.2,100\n"
                      "s2,A,1.7,100\n";
    assert_int_equal(uhpc_write_file_atomic(csv, bad, strlen(bad)), 0);
    uhpc_error_clear();
    assert_int_equal(uhpc_report_correlation(csv, dir2, &o), -1);
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
    assert_non_null(strstr(uhpc_error_message(), "line 3"));
    assert_non_null(strstr(uhpc_error_message(), "clinker_ratio"));
    assert_false(uhpc_file_exists(dir2));
    uhpc_error_clear();
}

static void run_report(void **state)
{
    (void)state;
    char dir[4096], h5[4096], p[4200], q[4200];
    tu_path(dir, sizeof dir, "rep_run");
    tu_path(h5, sizeof h5, "rep_run_results.h5");
    rm_rf(dir);
    fx_opts fo;
    fx_defaults(&fo);
    uhpc_error_clear();
    assert_int_equal(fx_write_results(h5, &fo), 0);
    uhpc_report_opts o;
    uhpc_report_opts_default(&o);
    o.quiet = 1;
    if (uhpc_report_run(h5, dir, &o))
        fail_msg("%s", uhpc_error_message());
    const char *figs[] = {"hysteresis",    "strain_n",     "strain_nnf", "stiffness_n",
                          "stiffness_nnf", "broken_bonds", "stress_hist"};
    for (size_t i = 0; i < sizeof figs / sizeof *figs; i++)
        check_png(dir, figs[i], 800, 560, 0);
    check_png(dir, "stress_map", 0, 560, 800);
    snprintf(p, sizeof p, "%s/run.html", dir);
    snprintf(q, sizeof q, "%s/run.json", dir);
    assert_true(check_html_json(p, q) > 40);
    json_error_t je;
    json_t *r = json_load_file(q, 0, &je);
    assert_non_null(r);
    assert_int_equal(json_array_size(jget(r, "figures")), 16);
    /* stages: N = 1 and the snapshots at exactly 0.3, 0.6, 0.9 of N_f = 50 (not N = 5) */
    const long cyc[4] = {1, 15, 30, 45};
    double nb = fx_n_binder();
    for (int k = 0; k < 4; k++) {
        char key[64];
        snprintf(key, sizeof key, "stages/%d/cycle", k);
        assert_int_equal(json_integer_value(jget(r, key)), cyc[k]);
        snprintf(key, sizeof key, "stages/%d/n_binder_particles", k);
        assert_int_equal(json_integer_value(jget(r, key)), (int)nb);
        /* +-amp alternating over an even count: mean 80 exactly (aggregates excluded),
         * sample sd amp sqrt(n / (n - 1)) */
        snprintf(key, sizeof key, "stages/%d/mean_mpa", k);
        assert_true(fabs(jd(r, key) - FX_STRESS_MEAN_MPA) < 1e-9);
        snprintf(key, sizeof key, "stages/%d/sd_mpa", k);
        assert_true(fabs(jd(r, key) - fx_amp_mpa((int)cyc[k]) * sqrt(nb / (nb - 1))) < 1e-9);
        snprintf(key, sizeof key, "stages/%d/max_mpa", k);
        assert_true(fabs(jd(r, key) - (FX_STRESS_MEAN_MPA + fx_amp_mpa((int)cyc[k]))) < 1e-9);
        snprintf(key, sizeof key, "stages/%d/n_particles_in_section", k);
        assert_int_equal(json_integer_value(jget(r, key)), FX_NX * FX_NZ);
    }
    assert_true(fabs(jd(r, "stages/2/n_over_nf") - 0.6) < 1e-12);
    /* broken-bond ratios: binder (4 + 49) / 1000, ITZ (10 + 49 * 3) / 500 */
    assert_true(fabs(jd(r, "summary/broken_ratio_binder_percent") - 5.3) < 1e-9);
    assert_true(fabs(jd(r, "summary/broken_ratio_itz_percent") - 31.4) < 1e-9);
    assert_true(fabs(jd(r, "summary/broken_ratio_aggregate_percent")) < 1e-12);
    double k1 = 75e6 / (fx_strain_max(1) - fx_strain_min(1)) * 1e-9;
    double k50 = 75e6 / (fx_strain_max(50) - fx_strain_min(50)) * 1e-9;
    assert_true(fabs(jd(r, "summary/secant_stiffness_first_gpa") - k1) < 1e-9);
    assert_true(fabs(jd(r, "summary/secant_stiffness_last_gpa") - k50) < 1e-9);
    assert_true(fabs(jd(r, "summary/strain_max_last_permille") - fx_strain_max(50) * 1e3) < 1e-12);
    assert_int_equal(json_integer_value(jget(r, "summary/cycles_to_failure")), 50);
    json_decref(r);
    const char *csvs[] = {"cycles.csv", "stress_stages.csv", "stress_hist.csv"};
    for (int i = 0; i < 3; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, csvs[i]);
        assert_true(uhpc_file_exists(p));
    }
    /* cycles.csv has one row per cycle below the header */
    snprintf(p, sizeof p, "%s/cycles.csv", dir);
    uhpc_csv t;
    assert_int_equal(uhpc_csv_read(p, &t), 0);
    assert_int_equal(t.nrows, 50);
    uhpc_csv_free(&t);
}

static void static_and_runout_runs(void **state)
{
    (void)state;
    char dir[4096], h5[4096], p[4200], q[4200];
    tu_path(dir, sizeof dir, "rep_static");
    tu_path(h5, sizeof h5, "rep_static.h5");
    rm_rf(dir);
    fx_opts fo;
    fx_defaults(&fo);
    fo.static_run = 1;
    fo.cycles = 1;
    uhpc_error_clear();
    assert_int_equal(fx_write_results(h5, &fo), 0);
    uhpc_report_opts o;
    uhpc_report_opts_default(&o);
    o.quiet = 1;
    if (uhpc_report_run(h5, dir, &o))
        fail_msg("%s", uhpc_error_message());
    check_png(dir, "hysteresis", 800, 560, 0);
    check_png(dir, "stress_hist", 800, 560, 0);
    snprintf(p, sizeof p, "%s/strain_n.png", dir);
    assert_false(uhpc_file_exists(p)); /* no cycles in a static run */
    snprintf(p, sizeof p, "%s/run.html", dir);
    snprintf(q, sizeof q, "%s/run.json", dir);
    assert_true(check_html_json(p, q) > 5);
    json_error_t je;
    json_t *r = json_load_file(q, 0, &je);
    assert_true(fabs(jd(r, "summary/strength_mpa") - 190) < 1e-9);
    assert_string_equal(json_string_value(jget(r, "stages/0/snapshot")), "static_peak");
    json_decref(r);

    /* runout: N/N_f falls back to the last completed cycle and says so */
    tu_path(dir, sizeof dir, "rep_runout");
    rm_rf(dir);
    fx_defaults(&fo);
    fo.failed = 0;
    fo.cycles = 60;
    assert_int_equal(fx_write_results(h5, &fo), 0);
    if (uhpc_report_run(h5, dir, &o))
        fail_msg("%s", uhpc_error_message());
    snprintf(q, sizeof q, "%s/run.json", dir);
    r = json_load_file(q, 0, &je);
    assert_true(fabs(jd(r, "summary/n_f_used") - 60) < 1e-12);
    assert_non_null(strstr(json_string_value(jget(r, "warnings/0")), "runout"));
    assert_int_equal(json_integer_value(jget(r, "stages/3/cycle")), 45); /* 0.9 * 60 = 54 */
    json_decref(r);
}

static void missing_dataset(void **state)
{
    (void)state;
    const char *omit[] = {"/cycles/secant_stiffness_pa", "/timeseries/stress_pa",
                          "/snapshots/cycle_000030/stress_tensor"};
    for (int i = 0; i < 3; i++) {
        char dir[4096], h5[4096];
        tu_path(dir, sizeof dir, "rep_missing");
        tu_path(h5, sizeof h5, "rep_missing.h5");
        rm_rf(dir);
        fx_opts fo;
        fx_defaults(&fo);
        fo.omit = omit[i];
        uhpc_error_clear();
        assert_int_equal(fx_write_results(h5, &fo), 0);
        uhpc_report_opts o;
        uhpc_report_opts_default(&o);
        o.quiet = 1;
        assert_int_equal(uhpc_report_run(h5, dir, &o), -1);
        assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
        if (!strstr(uhpc_error_message(), omit[i]) || !strstr(uhpc_error_message(), h5))
            fail_msg("message does not name %s: %s", omit[i], uhpc_error_message());
        assert_false(uhpc_file_exists(dir));
        uhpc_error_clear();
    }
}

static void runs_report(void **state)
{
    (void)state;
    char rd[4096], out[4096], p[4200], q[4200], ref[4200], band[4200];
    tu_path(rd, sizeof rd, "rep_runs_in");
    tu_path(out, sizeof out, "rep_runs_out");
    rm_rf(rd);
    rm_rf(out);
    assert_int_equal(uhpc_mkdir_p(rd), 0);
    /* UHPC delta 6: N = 40, 50, 60 -> mean 50, sd 10; binder delta 8: two runouts at 300 */
    const int ncyc[5] = {40, 50, 60, 300, 300};
    fx_opts fo;
    for (int i = 0; i < 5; i++) {
        fx_defaults(&fo);
        fo.cycles = ncyc[i];
        fo.failed = i < 3;
        fo.snapshots = 0;
        fo.material = i < 3 ? "UHPC" : "binder";
        fo.delta = i < 3 ? 6 : 8;
        snprintf(p, sizeof p, "%s/run%d/results.h5", rd, i);
        snprintf(q, sizeof q, "%s/run%d", rd, i);
        assert_int_equal(uhpc_mkdir_p(q), 0);
        uhpc_error_clear();
        assert_int_equal(fx_write_results(p, &fo), 0);
    }
    const char *src = getenv("UHPC_SOURCE");
    snprintf(ref, sizeof ref, "%s/data/paper/table5_lifetime.csv", src ? src : ".");
    tu_path(band, sizeof band, "rep_runs_band.csv");
    const char *bt = "Smax,N_low,N_high\n0.75,30,400\n0.85,5,80\n";
    assert_int_equal(uhpc_write_file_atomic(band, bt, strlen(bt)), 0);
    uhpc_report_opts o;
    uhpc_report_opts_default(&o);
    o.quiet = 1;
    uhpc_error_clear();
    if (uhpc_report_runs(rd, out, band, ref, &o))
        fail_msg("%s", uhpc_error_message());
    check_png(out, "sn", 800, 560, 0);
    snprintf(p, sizeof p, "%s/runs.html", out);
    snprintf(q, sizeof q, "%s/runs.json", out);
    assert_true(check_html_json(p, q) > 20);
    json_error_t je;
    json_t *r = json_load_file(q, 0, &je);
    assert_non_null(r);
    assert_string_equal(json_string_value(jget(r, "labels_from")),
                        "root attributes material and delta");
    assert_string_equal(json_string_value(jget(r, "lifetime_table/0/material")), "UHPC");
    assert_true(fabs(jd(r, "lifetime_table/0/mean_cycles") - 50) < 1e-12);
    assert_true(fabs(jd(r, "lifetime_table/0/sd_cycles") - 10) < 1e-12);
    assert_true(fabs(jd(r, "lifetime_table/0/reference/mean_cycles") - 56) < 1e-12);
    assert_true(fabs(jd(r, "lifetime_table/0/reference/sd_cycles") - 14) < 1e-12);
    assert_string_equal(json_string_value(jget(r, "lifetime_table/1/display")), ">300");
    assert_true(fabs(jd(r, "lifetime_table/1/reference/lower_bound_cycles") - 300) < 1e-12);
    assert_int_equal(json_integer_value(jget(r, "lifetime_table/1/n_runout")), 2);
    json_decref(r);
    /* the CSV reads back with the strict reader; not-available values are empty fields */
    snprintf(p, sizeof p, "%s/lifetime_table.csv", out);
    uhpc_csv t;
    assert_int_equal(uhpc_csv_read(p, &t), 0);
    assert_int_equal(t.nrows, 2);
    double v;
    int cm = uhpc_csv_col(&t, "mean_cycles", 1), cs = uhpc_csv_col(&t, "sd_cycles", 1);
    assert_int_equal(uhpc_csv_double(&t, 0, cm, &v), 0);
    assert_true(v == 50);
    assert_int_equal(uhpc_csv_double(&t, 0, cs, &v), 0);
    assert_true(fabs(v - 10) < 1e-12);
    assert_string_equal(uhpc_csv_cell(&t, 1, cm), "");
    uhpc_csv_free(&t);

    /* a manifest overrides the attributes: relabel all five as one material, delta 3 */
    snprintf(p, sizeof p, "%s/runs.csv", rd);
    const char *man = "results,material,delta\nrun0/results.h5,M,3\nrun1/results.h5,M,3\n"
                      "run2/results.h5,M,3\n";
    assert_int_equal(uhpc_write_file_atomic(p, man, strlen(man)), 0);
    rm_rf(out);
    uhpc_error_clear();
    if (uhpc_report_runs(rd, out, NULL, NULL, &o))
        fail_msg("%s", uhpc_error_message());
    snprintf(q, sizeof q, "%s/runs.json", out);
    r = json_load_file(q, 0, &je);
    assert_non_null(r);
    assert_string_equal(json_string_value(jget(r, "labels_from")), "runs.csv manifest");
    assert_int_equal(json_array_size(jget(r, "lifetime_table")), 1);
    assert_true(fabs(jd(r, "lifetime_table/0/delta") - 3) < 1e-12);
    assert_int_equal(json_integer_value(jget(r, "lifetime_table/0/n")), 3);
    json_decref(r);

    /* a manifest naming a missing file: error naming it, no output */
    const char *man2 = "results,material,delta\nrun0/results.h5,M,3\nnope.h5,M,3\n";
    assert_int_equal(uhpc_write_file_atomic(p, man2, strlen(man2)), 0);
    rm_rf(out);
    uhpc_error_clear();
    assert_int_equal(uhpc_report_runs(rd, out, NULL, NULL, &o), -1);
    assert_non_null(strstr(uhpc_error_message(), "nope.h5"));
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
    assert_false(uhpc_file_exists(out));
    uhpc_error_clear();
}

static void runs_with_real_band(void **state)
{
    (void)state;
    char bandp[4096], rd[4096], out[4096], p[4200];
    if (!tu_shared(bandp, sizeof bandp,
                   "data/fatigue-rwth-confatmod/c80_constant_amplitude_sn.csv"))
        skip();
    tu_path(rd, sizeof rd, "rep_runs_real_in");
    tu_path(out, sizeof out, "rep_runs_real_out");
    rm_rf(rd);
    rm_rf(out);
    assert_int_equal(uhpc_mkdir_p(rd), 0);
    for (int i = 0; i < 3; i++) {
        fx_opts fo;
        fx_defaults(&fo);
        fo.cycles = 30 + 10 * i;
        fo.snapshots = 0;
        fo.s_upper = 0.8;
        fo.material = "UHPC";
        fo.delta = 6;
        snprintf(p, sizeof p, "%s/r%d.h5", rd, i);
        uhpc_error_clear();
        assert_int_equal(fx_write_results(p, &fo), 0);
    }
    uhpc_report_opts o;
    uhpc_report_opts_default(&o);
    o.quiet = 1;
    uhpc_error_clear();
    if (uhpc_report_runs(rd, out, bandp, NULL, &o))
        fail_msg("%s", uhpc_error_message());
    check_png(out, "sn", 800, 560, 0);
    snprintf(p, sizeof p, "%s/runs.json", out);
    json_error_t je;
    json_t *r = json_load_file(p, 0, &je);
    assert_non_null(r);
    assert_string_equal(json_string_value(jget(r, "band/mode")), "points");
    assert_int_equal(json_integer_value(jget(r, "band/n_rows")), 12);
    assert_int_equal(json_integer_value(jget(r, "band/n_levels")), 2);
    json_decref(r);
}

/* Every table of html laid out within the page: the columns' right edges inside page_px, each
 * column at least as wide as its longest word at the table's font (unless words are broken), and
 * a table that runs past the page on one line carries that layout in its HTML. Returns the
 * number of tables that needed a layout. */
static int check_tables_fit(const char *html, double page_px)
{
    html_table_layout L[64];
    size_t n = 0;
    assert_int_equal(html_table_layouts(html, page_px, L, 64, &n), 0);
    assert_true(n > 0);
    int laid_out = 0;
    for (size_t k = 0; k < n; k++) {
        double edge = 1;
        for (int c = 0; c < L[k].ncols; c++) {
            edge += L[k].col_px[c];
            if (edge > page_px + 1e-6)
                fail_msg("table %zu: column %d ends at %.1f px, past the page (%.0f px)", k, c,
                         edge, page_px);
            if (!L[k].broken && L[k].col_px[c] + 1e-6 < L[k].font_scale * L[k].word_px[c] + 16)
                fail_msg("table %zu: column %d (%.1f px) narrower than its longest word (%.1f)", k,
                         c, L[k].col_px[c], L[k].font_scale * L[k].word_px[c]);
        }
        assert_true(L[k].font_scale >= 0.7 - 1e-12 && L[k].font_scale <= 1);
        if (L[k].fits_naturally) {
            assert_true(L[k].natural_width_px <= page_px);
            continue;
        }
        laid_out++;
        assert_true(L[k].natural_width_px > page_px);
        /* the HTML carries the layout: table width and one <col> per column */
        char want[128];
        snprintf(want, sizeof want,
                 "<table style=\"table-layout:fixed;width:%.0fpx;font-size:%.0f%%",
                 ceil(L[k].width_px), 100 * L[k].font_scale);
        if (strncmp(html + L[k].offset, want, strlen(want)))
            fail_msg("table %zu: expected %s, found %.80s", k, want, html + L[k].offset);
        assert_true(ceil(L[k].width_px) <= page_px);
        const char *cg = strstr(html + L[k].offset, "<colgroup>");
        const char *ce = strstr(html + L[k].offset, "</colgroup>");
        assert_non_null(cg);
        int cols = 0;
        for (const char *q = strstr(cg, "<col "); q && q < ce; q = strstr(q + 4, "<col "))
            cols++;
        assert_int_equal(cols, L[k].ncols);
    }
    return laid_out;
}

/* Report tables with long names and many rows fit the page: the correlation report of 40
 * specimens whose names and materials are long phrases (the columns share the page), and one
 * whose specimen names are single long words (the font shrinks, then words break). */
static void tables_fit_page(void **state)
{
    (void)state;
    char dir[4096], csv[4096], p[4200];
    tu_path(csv, sizeof csv, "rep_wide.csv");
    for (int variant = 0; variant < 2; variant++) {
        sbuf t = {0};
        sb_puts(&t, "specimen,material,clinker_ratio,cycles_to_failure,runout\n");
        for (int i = 0; i < 40; i++) {
            const char *mat = i % 2 ? "UHPC with CEM I 52.5 R and 8 % silica fume, water/binder "
                                      "0.18, heat cured at 90 C for 48 h, batch of March"
                                    : "UHPC with CEM III/A 42.5 N and quartz flour, water/binder "
                                      "0.20, cured in water at 20 C for 28 days";
            if (variant == 0)
                sb_printf(&t,
                          "cylinder %d of 8 x 16 mm cut from the second cast of the long "
                          "series,\"%s\",%.3f,%d,0\n",
                          i, mat, 0.1 + 0.01 * i, 100 + 37 * i * i);
            else
                sb_printf(&t,
                          "specimen_%03d_cylinder_8x16mm_second_cast_long_series_without_any_"
                          "spaces_in_its_identifier,\"%s\",%.3f,%d,0\n",
                          i, mat, 0.1 + 0.01 * i, 100 + 37 * i * i);
        }
        assert_int_equal(uhpc_write_file_atomic(csv, t.s, t.n), 0);
        sb_free(&t);
        tu_path(dir, sizeof dir, variant ? "rep_wide_words" : "rep_wide");
        rm_rf(dir);
        uhpc_report_opts o;
        uhpc_report_opts_default(&o);
        o.quiet = 1;
        uhpc_error_clear();
        if (uhpc_report_correlation(csv, dir, &o))
            fail_msg("%s", uhpc_error_message());
        snprintf(p, sizeof p, "%s/correlation.html", dir);
        char *h;
        size_t n;
        assert_int_equal(uhpc_read_file(p, &h, &n), 0);
        int laid = check_tables_fit(h, HTML_PAGE_PX);
        fprintf(stderr, "variant %d: %d table(s) given a layout\n", variant, laid);
        assert_true(laid >= 1); /* the specimens table ran past the page */
        html_table_layout L[64];
        size_t nt = 0;
        assert_int_equal(html_table_layouts(h, HTML_PAGE_PX, L, 64, &nt), 0);
        double min_scale = 1;
        for (size_t k = 0; k < nt; k++)
            min_scale = fmin(min_scale, L[k].font_scale);
        if (variant == 1) /* words of ~800 px do not fit beside the rest at full size */
            assert_true(min_scale < 1);
        free(h);
        char q[4200];
        snprintf(q, sizeof q, "%s/correlation.json", dir);
        assert_true(check_html_json(p, q) > 20); /* the numbers are still the JSON's */
    }
    /* a table that fits is left as the browser lays it out */
    sbuf b = {0};
    sb_puts(&b, "<table>\n<tr><th>a</th><th>b</th></tr>\n<tr><td>1</td><td>2</td></tr>\n</table>");
    assert_int_equal(html_fit_tables(&b, HTML_PAGE_PX), 0);
    assert_null(strstr(b.s, "table-layout"));
    assert_int_equal(check_tables_fit(b.s, HTML_PAGE_PX), 0);
    sb_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(log_tick_labels),     cmocka_unit_test(correlation_report),
        cmocka_unit_test(run_report),          cmocka_unit_test(static_and_runout_runs),
        cmocka_unit_test(missing_dataset),     cmocka_unit_test(runs_report),
        cmocka_unit_test(runs_with_real_band), cmocka_unit_test(tables_fit_page),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
