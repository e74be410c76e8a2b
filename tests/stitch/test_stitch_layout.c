/* uhpc stitch input: grid walks for every order and start corner (against hand-written tables),
 * option parsing, TileConfiguration.txt parsing, and bad tile sets (missing tiles, unequal sizes
 * or depths, unreadable files, wrong counts) refused with the file named. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* expected cell (row * cols + col) of acquisition index k, 2 rows x 3 cols */
static void check_walk(uhpc_stitch_order o, uhpc_stitch_corner c, const int *want)
{
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = 2;
    l.cols = 3;
    l.order = o;
    l.start = c;
    for (int k = 0; k < 6; k++) {
        int r, col;
        uhpc_stitch_grid_cell(&l, k, &r, &col);
        assert_int_equal(r * 3 + col, want[k]);
    }
}

static void test_walks(void **state)
{
    (void)state;
    /* cells:  0 1 2
     *         3 4 5 */
    check_walk(UHPC_STITCH_ROW_BY_ROW, UHPC_STITCH_TOP_LEFT, (int[]){0, 1, 2, 3, 4, 5});
    check_walk(UHPC_STITCH_ROW_BY_ROW, UHPC_STITCH_TOP_RIGHT, (int[]){2, 1, 0, 5, 4, 3});
    check_walk(UHPC_STITCH_ROW_BY_ROW, UHPC_STITCH_BOTTOM_LEFT, (int[]){3, 4, 5, 0, 1, 2});
    check_walk(UHPC_STITCH_ROW_BY_ROW, UHPC_STITCH_BOTTOM_RIGHT, (int[]){5, 4, 3, 2, 1, 0});
    check_walk(UHPC_STITCH_COLUMN_BY_COLUMN, UHPC_STITCH_TOP_LEFT, (int[]){0, 3, 1, 4, 2, 5});
    check_walk(UHPC_STITCH_COLUMN_BY_COLUMN, UHPC_STITCH_BOTTOM_RIGHT, (int[]){5, 2, 4, 1, 3, 0});
    check_walk(UHPC_STITCH_SNAKE_ROWS, UHPC_STITCH_TOP_LEFT, (int[]){0, 1, 2, 5, 4, 3});
    check_walk(UHPC_STITCH_SNAKE_ROWS, UHPC_STITCH_TOP_RIGHT, (int[]){2, 1, 0, 3, 4, 5});
    check_walk(UHPC_STITCH_SNAKE_ROWS, UHPC_STITCH_BOTTOM_LEFT, (int[]){3, 4, 5, 2, 1, 0});
    check_walk(UHPC_STITCH_SNAKE_ROWS, UHPC_STITCH_BOTTOM_RIGHT, (int[]){5, 4, 3, 0, 1, 2});
    check_walk(UHPC_STITCH_SNAKE_COLUMNS, UHPC_STITCH_TOP_LEFT, (int[]){0, 3, 4, 1, 2, 5});
    check_walk(UHPC_STITCH_SNAKE_COLUMNS, UHPC_STITCH_TOP_RIGHT, (int[]){2, 5, 4, 1, 0, 3});
    check_walk(UHPC_STITCH_SNAKE_COLUMNS, UHPC_STITCH_BOTTOM_LEFT, (int[]){3, 0, 1, 4, 5, 2});
}

static void test_parse(void **state)
{
    (void)state;
    int r, c;
    assert_int_equal(uhpc_stitch_parse_grid("7x5", &r, &c), 0);
    assert_int_equal(r, 7);
    assert_int_equal(c, 5);
    assert_int_equal(uhpc_stitch_parse_grid("7x", &r, &c), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINVAL);
    uhpc_error_clear();
    assert_int_equal(uhpc_stitch_parse_grid("0x3", &r, &c), -1);
    uhpc_error_clear();
    assert_int_equal(uhpc_stitch_parse_grid("3x3x", &r, &c), -1);
    uhpc_error_clear();
    uhpc_stitch_order o;
    assert_int_equal(uhpc_stitch_parse_order("serpentine", &o), 0);
    assert_int_equal(o, UHPC_STITCH_SNAKE_ROWS);
    assert_int_equal(uhpc_stitch_parse_order("column-by-column", &o), 0);
    assert_int_equal(o, UHPC_STITCH_COLUMN_BY_COLUMN);
    assert_int_equal(uhpc_stitch_parse_order("diagonal", &o), -1);
    assert_non_null(strstr(uhpc_error_message(), "diagonal"));
    uhpc_error_clear();
    uhpc_stitch_corner k;
    assert_int_equal(uhpc_stitch_parse_corner("br", &k), 0);
    assert_int_equal(k, UHPC_STITCH_BOTTOM_RIGHT);
    assert_int_equal(uhpc_stitch_parse_corner("middle", &k), -1);
    uhpc_error_clear();
}

static void make_tile(const char *path, size_t w, size_t h, int bits, float v)
{
    uhpc_image img;
    assert_int_equal(uhpc_image_alloc(&img, w, h, bits), 0);
    for (size_t i = 0; i < w * h; i++)
        img.data[i] = v + (float)(i % 7);
    assert_int_equal(uhpc_image_write_tiff(path, &img), 0);
    uhpc_image_free(&img);
}

static char dir[512];

static void fill_dir(int n)
{
    char cmd[1100];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    assert_int_equal(system(cmd), 0);
    mkdir(dir, 0755);
    for (int i = 1; i <= n; i++) {
        char p[1024];
        snprintf(p, sizeof p, "%s/t%d.tif", dir, i);
        make_tile(p, 64, 48, 8, (float)i);
    }
}

static void test_dir_sets(void **state)
{
    (void)state;
    tu_path(dir, sizeof dir, "stitch_layout");
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = 2;
    l.cols = 5;
    l.order = UHPC_STITCH_ROW_BY_ROW;
    l.overlap_x = 0.25;
    l.overlap_y = 0.5;
    fill_dir(10);
    uhpc_tileset ts;
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, NULL, 1), 0);
    assert_int_equal(ts.n, 10);
    assert_int_equal(ts.width, 64);
    assert_int_equal(ts.height, 48);
    /* natural order: t10 is the last tile, not the second */
    assert_non_null(strstr(ts.tile[9].path, "/t10.tif"));
    assert_non_null(strstr(ts.tile[1].path, "/t2.tif"));
    /* approximate positions: step (1 - overlap) * size */
    assert_true(ts.tile[6].row == 1 && ts.tile[6].col == 1);
    assert_true(ts.tile[6].x0 == 48 && ts.tile[6].y0 == 24);
    uhpc_tileset_free(&ts);

    /* missing tile: 9 files for 2 x 5 */
    char p[1024];
    snprintf(p, sizeof p, "%s/t7.tif", dir);
    unlink(p);
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, NULL, 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINVAL);
    assert_non_null(strstr(uhpc_error_message(), "holds 9 tile images"));
    assert_non_null(strstr(uhpc_error_message(), "2x5"));
    /* with a pattern, the missing file is named */
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, "t{i}.tif", 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ENOTFOUND);
    assert_non_null(strstr(uhpc_error_message(), "t7.tif"));
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, "t{x}.tif", 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINVAL);

    /* unequal size */
    make_tile(p, 64, 50, 8, 7);
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, NULL, 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
    assert_non_null(strstr(uhpc_error_message(), "t7.tif"));
    assert_non_null(strstr(uhpc_error_message(), "same size"));
    /* unequal depth */
    make_tile(p, 64, 48, 16, 7);
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, NULL, 1), -1);
    assert_non_null(strstr(uhpc_error_message(), "same depth"));
    /* unreadable file */
    FILE *f = fopen(p, "w");
    fputs("II*\0 this is not a TIFF", f);
    fclose(f);
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, NULL, 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
    assert_non_null(strstr(uhpc_error_message(), "t7.tif"));
    /* not a directory / absent */
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, p, NULL, 1), -1);
    uhpc_error_clear();
    snprintf(p, sizeof p, "%s/nope", dir);
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, p, NULL, 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ENOTFOUND);
    /* bad overlap */
    l.overlap_x = 1.0;
    uhpc_error_clear();
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, NULL, 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    uhpc_error_clear();
}

static int write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fputs(text, f);
    fclose(f);
    return 0;
}

static void test_config(void **state)
{
    (void)state;
    tu_path(dir, sizeof dir, "stitch_layout");
    fill_dir(3);
    char cfg[1024];
    snprintf(cfg, sizeof cfg, "%s/TileConfiguration.txt", dir);
    write_text(cfg, "# Define the number of dimensions we are working on\n"
                    "dim = 2\n\n# Define the image coordinates\n"
                    "t1.tif; ; (0.0, 0.0)\n"
                    "t2.tif; ; (51.2, -0.5)\n"
                    "  t3.tif ;; ( 102.4 , 1e-1 )  \n");
    uhpc_tileset ts;
    assert_int_equal(uhpc_tileset_from_config(&ts, cfg), 0);
    assert_int_equal(ts.n, 3);
    assert_true(ts.tile[1].x0 == 51.2 && ts.tile[1].y0 == -0.5);
    assert_true(ts.tile[2].x0 == 102.4 && ts.tile[2].y0 == 0.1);
    assert_non_null(strstr(ts.tile[2].path, "stitch_layout/t3.tif"));
    assert_int_equal(ts.rows, 0);
    uhpc_tileset_free(&ts);

    const struct {
        const char *text, *needle;
        int code;
    } bad[] = {
        {"dim = 3\nt1.tif; ; (0, 0, 0)\n", "dim = 2", UHPC_EFORMAT},
        {"dim = 2\nt1.tif; ; (0, zero)\n", ":2:", UHPC_EFORMAT},
        {"dim = 2\nt1.tif (0, 0)\n", ":2:", UHPC_EFORMAT},
        {"dim = 2\n\n# nothing\n", "no tiles", UHPC_EFORMAT},
        {"dim = 2\nt1.tif; ; (0, 0)\nt1.tif; ; (50, 0)\n", "listed twice", UHPC_EFORMAT},
        {"dim = 2\nt1.tif; ; (0, 0)\nt9.tif; ; (50, 0)\n", "t9.tif", UHPC_ENOTFOUND},
        {"multiseries = true\n", "multi-series", UHPC_EFORMAT},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        write_text(cfg, bad[k].text);
        uhpc_error_clear();
        assert_int_equal(uhpc_tileset_from_config(&ts, cfg), -1);
        if (!strstr(uhpc_error_message(), bad[k].needle))
            fail_msg("case %zu: message \"%s\" lacks \"%s\"", k, uhpc_error_message(),
                     bad[k].needle);
        assert_int_equal(uhpc_error_code(), bad[k].code);
    }
    uhpc_error_clear();
    snprintf(cfg, sizeof cfg, "%s/absent.txt", dir);
    assert_int_equal(uhpc_tileset_from_config(&ts, cfg), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ENOTFOUND);
    uhpc_error_clear();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_walks),
        cmocka_unit_test(test_parse),
        cmocka_unit_test(test_dir_sets),
        cmocka_unit_test(test_config),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
