#include "uhpc/config.h"
#include "uhpc/core.h"

#include <limits.h>
#include <math.h>
#include <string.h>

int uhpc_cfg_load(const char *path, json_t **root)
{
    *root = NULL;
    if (!uhpc_file_exists(path))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: no such file", path);
    json_error_t je;
    json_t *r = json_load_file(path, JSON_REJECT_DUPLICATES, &je);
    if (!r)
        return uhpc_error_set(UHPC_EFORMAT, "%s:%d:%d: malformed JSON: %s", path, je.line,
                              je.column, je.text);
    if (!json_is_object(r)) {
        json_decref(r);
        return uhpc_error_set(UHPC_EFORMAT, "%s: expected a JSON object at the top level", path);
    }
    *root = r;
    return 0;
}

static const char *type_name(uhpc_cfg_type t)
{
    switch (t) {
    case UHPC_CFG_DOUBLE:
        return "a number";
    case UHPC_CFG_INT:
        return "an integer";
    case UHPC_CFG_BOOL:
        return "true or false";
    case UHPC_CFG_STRING:
        return "a string";
    case UHPC_CFG_OBJECT:
        return "an object";
    case UHPC_CFG_ARRAY:
        return "an array";
    }
    return "?";
}

static int check_range(double v, const uhpc_cfg_field *f, const char *file, const char *where)
{
    int bad = isnan(v) || v > f->hi || (f->lo_open ? !(v > f->lo) : v < f->lo);
    if (!bad)
        return 0;
    return uhpc_error_set(UHPC_ERANGE,
                          "%s: key \"%s%s%s\" = %g is out of range: expected %s%g .. %g%s%s", file,
                          where, *where ? "." : "", f->key, v, f->lo_open ? "> " : "", f->lo, f->hi,
                          f->unit && *f->unit ? " " : "", f->unit ? f->unit : "");
}

int uhpc_cfg_apply(const json_t *obj, const char *file, const char *where,
                   const uhpc_cfg_field *fields, size_t nfields, void *dst)
{
    const char *sep = *where ? "." : "";
    if (!json_is_object(obj))
        return uhpc_error_set(UHPC_EKEY, "%s: \"%s\" must be an object", file, where);
    const char *key;
    json_t *val;
    json_object_foreach((json_t *)obj, key, val)
    {
        size_t i;
        for (i = 0; i < nfields; i++)
            if (strcmp(fields[i].key, key) == 0)
                break;
        if (i == nfields) {
            char allowed[1024] = "";
            for (size_t k = 0; k < nfields; k++) {
                strncat(allowed, fields[k].key, sizeof allowed - strlen(allowed) - 3);
                if (k + 1 < nfields)
                    strncat(allowed, ", ", sizeof allowed - strlen(allowed) - 1);
            }
            return uhpc_error_set(UHPC_EKEY, "%s: unknown key \"%s%s%s\" (allowed here: %s)", file,
                                  where, sep, key, allowed);
        }
        const uhpc_cfg_field *f = &fields[i];
        char *p = (char *)dst + f->offset;
        switch (f->type) {
        case UHPC_CFG_DOUBLE: {
            double v;
            if (json_is_number(val))
                v = json_number_value(val);
            else if (json_is_string(val) && isinf(f->hi) &&
                     (strcmp(json_string_value(val), "inf") == 0 ||
                      strcmp(json_string_value(val), "infinity") == 0))
                v = INFINITY;
            else
                return uhpc_error_set(UHPC_EKEY, "%s: key \"%s%s%s\" must be %s%s", file, where,
                                      sep, key, type_name(f->type),
                                      isinf(f->hi) ? " or \"inf\"" : "");
            if (check_range(v, f, file, where))
                return -1;
            *(double *)p = v;
            break;
        }
        case UHPC_CFG_INT: {
            if (!json_is_integer(val))
                return uhpc_error_set(UHPC_EKEY, "%s: key \"%s%s%s\" must be %s", file, where, sep,
                                      key, type_name(f->type));
            double v = (double)json_integer_value(val);
            if (check_range(v, f, file, where))
                return -1;
            if (json_integer_value(val) < INT_MIN || json_integer_value(val) > INT_MAX)
                return uhpc_error_set(UHPC_ERANGE, "%s: key \"%s%s%s\" = %lld does not fit an int",
                                      file, where, sep, key, (long long)json_integer_value(val));
            *(int *)p = (int)json_integer_value(val);
            break;
        }
        case UHPC_CFG_BOOL:
            if (!json_is_boolean(val))
                return uhpc_error_set(UHPC_EKEY, "%s: key \"%s%s%s\" must be %s", file, where, sep,
                                      key, type_name(f->type));
            *(int *)p = json_is_true(val);
            break;
        case UHPC_CFG_STRING: {
            if (!json_is_string(val))
                return uhpc_error_set(UHPC_EKEY, "%s: key \"%s%s%s\" must be %s", file, where, sep,
                                      key, type_name(f->type));
            if (f->size == 0)
                return uhpc_error_set(UHPC_EINTERNAL,
                                      "%s: key \"%s%s%s\": the field table gives it no storage",
                                      file, where, sep, key);
            size_t len = strlen(json_string_value(val));
            if (len >= f->size)
                return uhpc_error_set(UHPC_ERANGE,
                                      "%s: key \"%s%s%s\" is %zu characters long, at most %zu "
                                      "allowed",
                                      file, where, sep, key, len, f->size - 1);
            memcpy(p, json_string_value(val), len + 1);
            break;
        }
        case UHPC_CFG_OBJECT:
            if (!json_is_object(val))
                return uhpc_error_set(UHPC_EKEY, "%s: key \"%s%s%s\" must be %s", file, where, sep,
                                      key, type_name(f->type));
            break;
        case UHPC_CFG_ARRAY:
            if (!json_is_array(val))
                return uhpc_error_set(UHPC_EKEY, "%s: key \"%s%s%s\" must be %s", file, where, sep,
                                      key, type_name(f->type));
            break;
        }
    }
    for (size_t i = 0; i < nfields; i++)
        if (fields[i].required && !json_object_get(obj, fields[i].key))
            return uhpc_error_set(UHPC_EKEY, "%s: missing required key \"%s%s%s\" (%s%s%s)", file,
                                  where, sep, fields[i].key, type_name(fields[i].type),
                                  fields[i].unit && *fields[i].unit ? ", " : "",
                                  fields[i].unit ? fields[i].unit : "");
    return 0;
}

int uhpc_cfg_object(const json_t *obj, const char *file, const char *where, const char *key,
                    int required, const json_t **out)
{
    *out = NULL;
    const json_t *v = json_object_get(obj, key);
    const char *sep = *where ? "." : "";
    if (!v) {
        if (required)
            return uhpc_error_set(UHPC_EKEY, "%s: missing required key \"%s%s%s\" (an object)",
                                  file, where, sep, key);
        return 0;
    }
    if (!json_is_object(v))
        return uhpc_error_set(UHPC_EKEY, "%s: key \"%s%s%s\" must be an object", file, where, sep,
                              key);
    *out = v;
    return 0;
}

int uhpc_cfg_set_dotted_value(json_t *obj, const char *key, json_t *v, const char *what)
{
    if (!v)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    if (!key[0] || key[0] == '.' || key[strlen(key) - 1] == '.' || strstr(key, "..")) {
        json_decref(v);
        return uhpc_error_set(UHPC_EKEY, "%s: \"%s\": expected a dotted key like bond.binder.E_b",
                              what, key);
    }
    char part[256];
    json_t *o = obj;
    const char *k = key;
    for (;;) {
        const char *dot = strchr(k, '.');
        if (!dot)
            break;
        size_t n = (size_t)(dot - k);
        if (n >= sizeof part) {
            json_decref(v);
            return uhpc_error_set(UHPC_EKEY, "%s: key \"%s\" is too long", what, key);
        }
        memcpy(part, k, n);
        part[n] = 0;
        json_t *c = json_object_get(o, part);
        if (!c) {
            c = json_object();
            json_object_set_new(o, part, c);
        } else if (!json_is_object(c)) {
            json_decref(v);
            return uhpc_error_set(UHPC_EKEY, "%s: key \"%.*s\" is not an object", what,
                                  (int)(dot - key), key);
        }
        o = c;
        k = dot + 1;
    }
    json_object_set_new(o, k, v);
    return 0;
}

int uhpc_cfg_set_dotted(json_t *obj, const char *key, const char *text, const char *what)
{
    json_error_t je;
    json_t *v = json_loads(text, JSON_DECODE_ANY | JSON_REJECT_DUPLICATES, &je);
    if (!v)
        v = json_string(text);
    if (!v)
        return uhpc_error_set(UHPC_EFORMAT, "%s: %s: the value is not valid UTF-8", what, key);
    return uhpc_cfg_set_dotted_value(obj, key, v, what);
}

int uhpc_cfg_set_assignment(json_t *obj, const char *assignment, const char *what)
{
    const char *eq = strchr(assignment, '=');
    if (!eq || eq == assignment)
        return uhpc_error_set(UHPC_EINVAL, "%s \"%s\": expected KEY=VALUE", what, assignment);
    char key[512];
    if ((size_t)(eq - assignment) >= sizeof key)
        return uhpc_error_set(UHPC_EKEY, "%s \"%s\": key too long", what, assignment);
    memcpy(key, assignment, (size_t)(eq - assignment));
    key[eq - assignment] = 0;
    return uhpc_cfg_set_dotted(obj, key, eq + 1, what);
}

int uhpc_cfg_merge(json_t *dst, const json_t *src)
{
    const char *key;
    json_t *val;
    json_object_foreach((json_t *)src, key, val)
    {
        json_t *d = json_object_get(dst, key);
        if (d && json_is_object(d) && json_is_object(val)) {
            if (uhpc_cfg_merge(d, val))
                return -1;
        } else if (json_object_set_new(dst, key, json_deep_copy(val))) {
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        }
    }
    return 0;
}

json_t *uhpc_cfg_dump(const uhpc_cfg_field *fields, size_t nfields, const void *src)
{
    json_t *o = json_object();
    for (size_t i = 0; o && i < nfields; i++) {
        const char *p = (const char *)src + fields[i].offset;
        json_t *v = NULL;
        switch (fields[i].type) {
        case UHPC_CFG_DOUBLE: {
            double d = *(const double *)p;
            v = isinf(d) ? json_string(d > 0 ? "inf" : "-inf") : json_real(d);
            break;
        }
        case UHPC_CFG_INT:
            v = json_integer(*(const int *)p);
            break;
        case UHPC_CFG_BOOL:
            v = json_boolean(*(const int *)p);
            break;
        case UHPC_CFG_STRING:
            v = json_string(p);
            break;
        default:
            continue;
        }
        json_object_set_new(o, fields[i].key, v);
    }
    return o;
}
