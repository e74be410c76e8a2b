/* libFuzzer target: the CSV reader (report/csv.c) on arbitrary bytes, every cell read as text,
 * double and long. */
#include "uhpc/core.h"
#include "uhpc/report.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = 0;
    uhpc_csv t;
    uhpc_error_clear();
    if (uhpc_csv_parse(text, size, "fuzz.csv", &t) == 0) {
        for (size_t r = 0; r < t.nrows; r++)
            for (size_t c = 0; c < t.ncols; c++) {
                double d;
                long l;
                (void)uhpc_csv_cell(&t, r, (int)c);
                uhpc_error_clear();
                (void)uhpc_csv_double(&t, r, (int)c, &d);
                uhpc_error_clear();
                (void)uhpc_csv_long(&t, r, (int)c, &l);
            }
        (void)uhpc_csv_col(&t, "specimen", 0);
        uhpc_csv_free(&t);
    }
    free(text);
    return 0;
}
