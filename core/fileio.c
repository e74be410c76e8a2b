/* Atomic output files, whole-file reads, directories and SHA-256 (OpenSSL EVP). */
#define _POSIX_C_SOURCE 200809L
#include "uhpc/core.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <openssl/evp.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Registry of temporary files that exist right now; removed at exit and on a fatal signal.
 * A fixed array keeps the signal handler async-signal-safe (only unlink()). */
#define UHPC_MAX_PENDING 64
static char pending[UHPC_MAX_PENDING][4096];
static volatile sig_atomic_t pending_used[UHPC_MAX_PENDING];
static int atexit_done;
static unsigned tmp_counter;

static void remove_pending(void)
{
    for (int i = 0; i < UHPC_MAX_PENDING; i++)
        if (pending_used[i]) {
            unlink(pending[i]);
            pending_used[i] = 0;
        }
}

void uhpc__remove_pending_files(void) /* also called from the signal handler */
{
    remove_pending();
}

static int reg_add(const char *path)
{
    if (!atexit_done) {
        atexit(remove_pending);
        atexit_done = 1;
    }
    for (int i = 0; i < UHPC_MAX_PENDING; i++)
        if (!pending_used[i]) {
            snprintf(pending[i], sizeof pending[i], "%s", path);
            pending_used[i] = 1;
            return 0;
        }
    return uhpc_error_set(UHPC_EINTERNAL, "too many output files open at once (max %d)",
                          UHPC_MAX_PENDING);
}

static void reg_del(const char *path)
{
    for (int i = 0; i < UHPC_MAX_PENDING; i++)
        if (pending_used[i] && strcmp(pending[i], path) == 0)
            pending_used[i] = 0;
}

int uhpc_out_begin(uhpc_out *o, const char *final_path)
{
    memset(o, 0, sizeof *o);
    if (strlen(final_path) >= sizeof o->final_path - 64)
        return uhpc_error_set(UHPC_EINVAL, "%s: output path too long", final_path);
    snprintf(o->final_path, sizeof o->final_path, "%s", final_path);
    char d[4096], b[4096];
    snprintf(d, sizeof d, "%s", final_path);
    snprintf(b, sizeof b, "%s", final_path);
    const char *dir = dirname(d), *base = basename(b);
    snprintf(o->tmp_path, sizeof o->tmp_path, "%s/.%s.tmp.%ld.%u", dir, base, (long)getpid(),
             tmp_counter++);
    if (reg_add(o->tmp_path))
        return -1;
    o->active = 1;
    return 0;
}

int uhpc_out_commit(uhpc_out *o)
{
    if (!o->active)
        return uhpc_error_set(UHPC_EINTERNAL, "%s: commit without begin", o->final_path);
    int fd = open(o->tmp_path, O_RDONLY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    if (rename(o->tmp_path, o->final_path) != 0) {
        int e = errno;
        uhpc_out_abort(o);
        return uhpc_error_set(UHPC_EIO, "%s: cannot rename temporary file into place: %s",
                              o->final_path, strerror(e));
    }
    reg_del(o->tmp_path);
    o->active = 0;
    return 0;
}

void uhpc_out_abort(uhpc_out *o)
{
    if (!o->active)
        return;
    unlink(o->tmp_path);
    reg_del(o->tmp_path);
    o->active = 0;
}

int uhpc_write_file_atomic(const char *path, const void *data, size_t n)
{
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    FILE *f = fopen(o.tmp_path, "wb");
    if (!f) {
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_EIO, "%s: cannot create: %s", path, strerror(errno));
    }
    size_t w = fwrite(data, 1, n, f);
    int bad = (w != n) | (fclose(f) != 0);
    if (bad) {
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_EIO, "%s: write failed", path);
    }
    return uhpc_out_commit(&o);
}

int uhpc_read_file(const char *path, char **data, size_t *n)
{
    *data = NULL;
    if (n)
        *n = 0;
    FILE *f = fopen(path, "rb");
    if (!f)
        return uhpc_error_set(errno == ENOENT ? UHPC_ENOTFOUND : UHPC_EIO, "%s: cannot open: %s",
                              path, strerror(errno));
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap + 1);
    if (!buf) {
        fclose(f);
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory reading file", path);
    }
    size_t r;
    while ((r = fread(buf + len, 1, cap - len, f)) > 0) {
        len += r;
        if (len == cap) {
            char *nb = realloc(buf, 2 * cap + 1);
            if (!nb) {
                free(buf);
                fclose(f);
                return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory reading file", path);
            }
            buf = nb;
            cap *= 2;
        }
    }
    int err = ferror(f);
    fclose(f);
    if (err) {
        free(buf);
        return uhpc_error_set(UHPC_EIO, "%s: read error", path);
    }
    buf[len] = 0;
    *data = buf;
    if (n)
        *n = len;
    return 0;
}

int uhpc_file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

int uhpc_mkdir_p(const char *path)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s", path);
    size_t len = strlen(tmp);
    if (len == 0)
        return uhpc_error_set(UHPC_EINVAL, "empty directory name");
    for (char *p = tmp + 1; *p; p++) {
        if (*p == '/') {
            *p = 0;
            if (mkdir(tmp, 0777) != 0 && errno != EEXIST)
                return uhpc_error_set(UHPC_EIO, "%s: cannot create directory: %s", tmp,
                                      strerror(errno));
            *p = '/';
        }
    }
    if (mkdir(tmp, 0777) != 0 && errno != EEXIST)
        return uhpc_error_set(UHPC_EIO, "%s: cannot create directory: %s", tmp, strerror(errno));
    struct stat st;
    if (stat(tmp, &st) != 0 || !S_ISDIR(st.st_mode))
        return uhpc_error_set(UHPC_EIO, "%s: exists and is not a directory", tmp);
    return 0;
}

static void to_hex(const unsigned char *md, unsigned len, char hex[65])
{
    static const char digits[] = "0123456789abcdef";
    for (unsigned i = 0; i < len && i < 32; i++) {
        hex[2 * i] = digits[md[i] >> 4];
        hex[2 * i + 1] = digits[md[i] & 15];
    }
    hex[64] = 0;
}

void uhpc_sha256_buf(const void *data, size_t n, char hex[65])
{
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned len = 0;
    EVP_Digest(data, n, md, &len, EVP_sha256(), NULL);
    to_hex(md, len, hex);
}

int uhpc_sha256_file(const char *path, char hex[65])
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return uhpc_error_set(errno == ENOENT ? UHPC_ENOTFOUND : UHPC_EIO, "%s: cannot open: %s",
                              path, strerror(errno));
    EVP_MD_CTX *ctx = EVP_MD_CTX_new();
    EVP_DigestInit_ex(ctx, EVP_sha256(), NULL);
    unsigned char buf[1 << 16];
    size_t r;
    while ((r = fread(buf, 1, sizeof buf, f)) > 0)
        EVP_DigestUpdate(ctx, buf, r);
    fclose(f);
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned len = 0;
    EVP_DigestFinal_ex(ctx, md, &len);
    EVP_MD_CTX_free(ctx);
    to_hex(md, len, hex);
    return 0;
}
