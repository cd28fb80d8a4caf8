/* summary.json output through the atomic writer (cJSON). cJSON 1.7.15 prints
 * NaN/Inf as null already, but the helpers make null explicitly so the output
 * does not depend on the cJSON version. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "mrsusp/io.h"
#include "io_internal.h"

mrs_status mrs_json_write(const cJSON *root, const char *path, mrs_error *err)
{
    mrs_error err_local;
    err = mrs_error_or(err, &err_local);
    if (!root || !path)
        return mrs_error_set(err, MRS_EINVAL, "mrs_json_write: NULL argument");
    char *text = cJSON_Print(root);
    if (!text)
        return mrs_error_set(err, MRS_ENOMEM, "%s: out of memory printing JSON", path);
    mrs_atomic_file *af = mrs_atomic_file_create(path, err);
    mrs_status st = af ? MRS_OK : (err->code);
    if (af) {
        FILE *f = mrs_atomic_file_stream(af);
        if (fputs(text, f) == EOF || fputc('\n', f) == EOF)
            st = mrs_error_set(err, MRS_EIO, "%s: write error", path);
        if (!st)
            st = mrs_atomic_file_commit(af, err);
        mrs_atomic_file_destroy(af);
    }
    cJSON_free(text);
    return st;
}

/* A number written with the shortest of 15–17 digits that reads back to the
 * same double (cJSON's own printer uses 15 digits whenever they come within
 * an ulp, so about one number in eight did not come back exactly); non-finite
 * numbers, which JSON cannot hold, become null. */
static cJSON *num_or_null(double x)
{
    if (!isfinite(x))
        return cJSON_CreateNull();
    char buf[40];
    mrs_io_format_exact(buf, x);
    return cJSON_CreateRaw(buf);
}

mrs_status mrs_json_add_number(cJSON *obj, const char *name, double x, mrs_error *err)
{
    if (!obj || !name)
        return mrs_error_set(err, MRS_EINVAL, "mrs_json_add_number: NULL argument");
    cJSON *v = num_or_null(x);
    if (!v || !cJSON_AddItemToObject(obj, name, v)) {
        cJSON_Delete(v);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory adding JSON number '%s'", name);
    }
    return MRS_OK;
}

mrs_status mrs_json_add_number_array(cJSON *obj, const char *name, const double *x, size_t n,
                                     mrs_error *err)
{
    if (!obj || !name || (!x && n))
        return mrs_error_set(err, MRS_EINVAL, "mrs_json_add_number_array: NULL argument");
    cJSON *arr = cJSON_CreateArray();
    if (!arr)
        return mrs_error_set(err, MRS_ENOMEM, "out of memory adding JSON array '%s'", name);
    for (size_t i = 0; i < n; i++) {
        cJSON *v = num_or_null(x[i]);
        if (!v || !cJSON_AddItemToArray(arr, v)) {
            cJSON_Delete(v);
            cJSON_Delete(arr);
            return mrs_error_set(err, MRS_ENOMEM, "out of memory adding JSON array '%s'", name);
        }
    }
    if (!cJSON_AddItemToObject(obj, name, arr)) {
        cJSON_Delete(arr);
        return mrs_error_set(err, MRS_ENOMEM, "out of memory adding JSON array '%s'", name);
    }
    return MRS_OK;
}

/* ---- the builder ------------------------------------------------------------ */

mrs_status mrs_json_builder_init(mrs_json_builder *b)
{
    b->status = MRS_OK;
    mrs_error_clear(&b->err);
    b->root = cJSON_CreateObject();
    if (!b->root)
        b->status = mrs_error_set(&b->err, MRS_ENOMEM, "out of memory building JSON");
    return b->status;
}

void mrs_json_builder_free(mrs_json_builder *b)
{
    if (!b)
        return;
    cJSON_Delete(b->root);
    b->root = NULL;
}

/* Put @p item into @p obj (under @p name, or appended when name is NULL);
 * @p item is consumed. Returns it, or NULL after a (recorded) failure. */
static cJSON *attach(mrs_json_builder *b, cJSON *obj, const char *name, cJSON *item)
{
    if (b->status) {
        cJSON_Delete(item);
        return NULL;
    }
    if (!obj) {
        cJSON_Delete(item);
        b->status = mrs_error_set(&b->err, MRS_EINVAL, "JSON value '%s' added to no container",
                                  name ? name : "(array item)");
        return NULL;
    }
    const int added =
        item && (name ? cJSON_AddItemToObject(obj, name, item) : cJSON_AddItemToArray(obj, item));
    if (!added) {
        cJSON_Delete(item);
        b->status = mrs_error_set(&b->err, MRS_ENOMEM, "out of memory building JSON ('%s')",
                                  name ? name : "array item");
        return NULL;
    }
    return item;
}

void mrs_json_num(mrs_json_builder *b, cJSON *obj, const char *name, double x)
{
    if (!b->status)
        attach(b, obj, name, num_or_null(x));
}

void mrs_json_nums(mrs_json_builder *b, cJSON *obj, const char *name, const double *x, size_t n)
{
    cJSON *a = mrs_json_arr(b, obj, name);
    for (size_t i = 0; a && i < n && !b->status; i++)
        attach(b, a, NULL, num_or_null(x[i]));
}

void mrs_json_str(mrs_json_builder *b, cJSON *obj, const char *name, const char *s)
{
    if (!b->status)
        attach(b, obj, name, cJSON_CreateString(s ? s : ""));
}

void mrs_json_bool(mrs_json_builder *b, cJSON *obj, const char *name, int x)
{
    if (!b->status)
        attach(b, obj, name, cJSON_CreateBool(x != 0));
}

cJSON *mrs_json_obj(mrs_json_builder *b, cJSON *obj, const char *name)
{
    return b->status ? NULL : attach(b, obj, name, cJSON_CreateObject());
}

cJSON *mrs_json_arr(mrs_json_builder *b, cJSON *obj, const char *name)
{
    return b->status ? NULL : attach(b, obj, name, cJSON_CreateArray());
}

void mrs_json_item(mrs_json_builder *b, cJSON *obj, const char *name, cJSON *item)
{
    attach(b, obj, name, item);
}

mrs_status mrs_json_builder_write(const mrs_json_builder *b, const char *path, mrs_error *err)
{
    if (b->status)
        return mrs_error_set(err, b->status, "%s: %s", path ? path : "JSON", b->err.msg);
    return mrs_json_write(b->root, path, err);
}
