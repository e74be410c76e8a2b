/* What the hostile-file tests share: the copy of a valid file that each case mutates, and the
 * check of a refusal (exit status 2 and a message naming the file and the object). The reading
 * call and what it must leave behind (no scene arrays, no results file) stay in each test. */
#ifndef UHPC_TEST_HOSTILE_H
#define UHPC_TEST_HOSTILE_H
#include "hostile/h5mutate.h"
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <string.h>

/* byte copy of file a to b (the valid file kept, the copy mutated) */
static inline void hm_copy_file(const char *a, const char *b)
{
    char *d;
    size_t n;
    assert_int_equal(uhpc_read_file(a, &d, &n), 0);
    FILE *f = fopen(b, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(d, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
    free(d);
}

/* the last error: exit status 2 and a message naming file, n1 and (unless NULL) n2 */
static inline void hm_expect_message(const char *file, const char *n1, const char *n2)
{
    const char *m = uhpc_error_message();
    fprintf(stderr, "  refused: %s\n", m);
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
    assert_non_null(strstr(m, file));
    assert_non_null(strstr(m, n1));
    if (n2)
        assert_non_null(strstr(m, n2));
}
#endif
