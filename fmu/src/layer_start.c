/* Start values from the FMU's own modelDescription.xml, of FMI 2.0 (<ScalarVariable
 * valueReference=...><Real start=.../>) or FMI 3.0 (<Float64 valueReference=... start="a b c">,
 * one value reference for an array); StartFormat says which.
 *
 * FMI 2.0 (section 2.2.7, attribute start): the start value "is also stored in the C
 * functions [Therefore, calling fmi2SetXXX to set start values is only necessary, if a
 * different value as stored in the xml file is desired.]". Tools change start values in
 * modelDescription.xml without rebuilding the binary (an SSP export configuring its FMU
 * copies, FMU editors), and hosts then rightly set nothing. So the layer
 * takes the start values of inputs and parameters from the modelDescription.xml next to the
 * resources directory at instantiation; the values compiled in are the fallback when there
 * is none (no resource location, a host that unpacked only the binary). The GUID still
 * pairs description and binary: it fixes the variables and their value references, while
 * the start values come from the description itself, so the two cannot disagree.
 *
 * A bound parameter (model_interface.h) keeps following its binding unless its start value was
 * edited to a value the binding does not give for the other start values: that one counts as
 * chosen, like a value the host sets. */
#include <ctype.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "layer.h"

#define PATH_SIZE 4096

/* Where scalar vr is among the inputs or parameters (value-reference layout of
 * model_interface.h); VAR_UNKNOWN for every other variable. */
static VarKind start_kind(unsigned long vr, int *index)
{
    unsigned long inputs = 2ul * FMU_NX, parameters = inputs + FMU_NU + FMU_NY;
    if (vr >= inputs && vr < inputs + FMU_NU) {
        *index = (int)(vr - inputs);
        return VAR_INPUT;
    }
    if (vr >= parameters && vr < parameters + FMU_NP) {
        *index = (int)(vr - parameters);
        return VAR_PARAMETER;
    }
    return VAR_UNKNOWN;
}

/* Replaces the last component of the directory path s ("resources") by modelDescription.xml. */
static void beside_resources(char *s)
{
    size_t len = strlen(s);
    char *slash;
    while (len > 1 && s[len - 1] == '/')
        s[--len] = '\0';
    slash = strrchr(s, '/');
    strcpy(slash ? slash + 1 : s, "modelDescription.xml");
}

/* The file system path of modelDescription.xml from the resources URI ("file:///dir/resources",
 * "file:/dir/resources", "file://localhost/dir/resources" or a bare path); 0 if there is none.
 * path has the percent-escapes decoded, raw has them as given (hosts differ). */
static int description_paths(const char *location, char *path, char *raw)
{
    const char *p = location;
    size_t n, i, j = 0;
    if (!p || !*p)
        return 0;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (p[0] == '/' && p[1] == '/') { /* an authority: empty or localhost only */
            const char *host = p + 2, *stop = strchr(host, '/');
            if (!stop || (stop != host && !(stop - host == 9 && strncmp(host, "localhost", 9) == 0)))
                return 0;
            p = stop;
        }
    } else if (strstr(p, "://")) {
        return 0; /* another scheme: nothing on the file system */
    }
    if (p[0] == '/' && isalpha((unsigned char)p[1]) && p[2] == ':')
        p++; /* "file:///C:/dir": a drive letter, not a root directory */
    n = strlen(p);
    if (n + sizeof "/modelDescription.xml" >= PATH_SIZE)
        return 0;
    for (i = 0; i < n; i++) {
        if (p[i] == '%' && isxdigit((unsigned char)p[i + 1]) && isxdigit((unsigned char)p[i + 2])) {
            char hex[3];
            hex[0] = p[i + 1];
            hex[1] = p[i + 2];
            hex[2] = '\0';
            path[j++] = (char)strtol(hex, NULL, 16);
            i += 2;
        } else {
            path[j++] = p[i];
        }
    }
    path[j] = '\0';
    memcpy(raw, p, n + 1);
    beside_resources(path);
    beside_resources(raw);
    return 1;
}

static char *read_file(const char *path, Allocate allocate, Release release)
{
    FILE *f = fopen(path, "rb");
    char *text = NULL;
    long size;
    if (!f)
        return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (size = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0) {
        text = allocate((size_t)size + 1, 1);
        if (text && fread(text, 1, (size_t)size, f) != (size_t)size) {
            release(text);
            text = NULL;
        }
        if (text)
            text[size] = '\0';
    }
    fclose(f);
    return text;
}

/* -- a scanner for the little of XML that is needed: element names and attribute values -- */

typedef struct {
    const char *name;   /* element name, not terminated */
    size_t name_len;
    const char *attrs;  /* first character after the name */
    int closing;        /* </name> */
} Tag;

/* The next tag at or after *pos (comments, declarations and processing instructions are
 * skipped); 0 at the end of the text. Quoted attribute values may contain '>'. */
static int next_tag(const char **pos, Tag *tag)
{
    const char *p = *pos;
    while ((p = strchr(p, '<')) != NULL) {
        if (strncmp(p, "<!--", 4) == 0) {
            const char *e = strstr(p + 4, "-->");
            if (!e)
                return 0;
            p = e + 3;
            continue;
        }
        if (p[1] == '?' || p[1] == '!') {
            p = strchr(p, '>');
            if (!p)
                return 0;
            continue;
        }
        tag->closing = p[1] == '/';
        tag->name = p + 1 + tag->closing;
        tag->name_len = strcspn(tag->name, " \t\r\n/>");
        tag->attrs = tag->name + tag->name_len;
        /* move past the tag, honouring quotes */
        for (p = tag->attrs; *p && *p != '>'; p++)
            if (*p == '"' || *p == '\'') {
                const char *q = strchr(p + 1, *p);
                if (!q)
                    return 0;
                p = q;
            }
        if (!*p)
            return 0;
        *pos = p + 1;
        return 1;
    }
    return 0;
}

static int is_tag(const Tag *tag, const char *name)
{
    return !tag->closing && tag->name_len == strlen(name) && strncmp(tag->name, name, tag->name_len) == 0;
}

/* The value of attribute `name` of the tag, copied into value (at most size - 1 characters);
 * 0 if the tag has no such attribute. */
static int attribute(const Tag *tag, const char *name, char *value, size_t size)
{
    const char *p = tag->attrs;
    size_t len = strlen(name);
    for (;;) {
        const char *key, *q;
        size_t key_len, n;
        char quote;
        while (*p && isspace((unsigned char)*p))
            p++;
        if (!*p || *p == '>' || *p == '/')
            return 0;
        key = p;
        key_len = strcspn(key, " \t\r\n=");
        p = key + key_len;
        while (isspace((unsigned char)*p))
            p++;
        if (*p != '=')
            return 0;
        p++;
        while (isspace((unsigned char)*p))
            p++;
        quote = *p;
        if (quote != '"' && quote != '\'')
            return 0;
        q = strchr(p + 1, quote);
        if (!q)
            return 0;
        if (key_len == len && strncmp(key, name, len) == 0) {
            n = (size_t)(q - p - 1);
            if (n >= size)
                n = size - 1;
            memcpy(value, p + 1, n);
            value[n] = '\0';
            return 1;
        }
        p = q + 1;
    }
}

/* xs:double in C whatever the host's locale (strtod reads the locale's decimal point). */
static int parse_double(const char *text, double *value)
{
    char buf[64], *end;
    const char *point = localeconv()->decimal_point;
    size_t i, n = strlen(text);
    while (n > 0 && isspace((unsigned char)text[n - 1]))
        n--;
    while (n > 0 && isspace((unsigned char)*text)) {
        text++;
        n--;
    }
    if (n == 0 || n >= sizeof buf)
        return 0;
    memcpy(buf, text, n);
    buf[n] = '\0';
    for (i = 0; i < n; i++)
        if (buf[i] == '.' && point && point[0] && point[1] == '\0')
            buf[i] = point[0];
    *value = strtod(buf, &end);
    return *end == '\0' && isfinite(*value);
}

/* The next number of the whitespace-separated list at *list (an FMI 3.0 array's start); 0 at
 * its end, -1 when the item is no finite number (its text in item). */
static int next_number(const char **list, char *item, size_t size, double *value)
{
    const char *p = *list;
    size_t n;
    while (isspace((unsigned char)*p))
        p++;
    if (!*p)
        return 0;
    n = strcspn(p, " \t\r\n");
    *list = p + n;
    if (n >= size)
        n = size - 1;
    memcpy(item, p, n);
    item[n] = '\0';
    return parse_double(item, value) ? 1 : -1;
}

/* Reads the start values of inputs and parameters of `text` into u_start and p_start;
 * returns 0, or 1 after logging what is wrong. */
static int scan_description(const char *text, const char *path, const Instantiation *how,
                            double *u_start, double *p_start)
{
    const StartFormat *format = how->format;
    const char *pos = text, *token_name = how->fmi_version == 3 ? "instantiationToken" : "guid";
    char value[16384], item[64]; /* value: the start list of an array of some hundred */
    Tag tag;
    int token_seen = 0;
    while (next_tag(&pos, &tag)) {
        unsigned long vr;
        const char *list;
        char *end;
        int count, k, got;
        double start;
        if (is_tag(&tag, "fmiModelDescription")) {
            char token[128];
            if (!attribute(&tag, token_name, token, sizeof token) || strcmp(token, FMU_GUID) != 0) {
                layer_log_error(how->log, "%s: %s is the description of another build (%s '%s', this "
                            "binary's is '%s')", how->function, path, token_name,
                            attribute(&tag, token_name, token, sizeof token) ? token : "(none)",
                            FMU_GUID);
                return 1;
            }
            token_seen = 1;
            continue;
        }
        if (!is_tag(&tag, format->element) || !attribute(&tag, "valueReference", value, sizeof value))
            continue;
        vr = strtoul(value, &end, 10);
        if (*end != '\0' || (count = format->count(vr)) == 0)
            continue;
        if (format->start_on_child && (!next_tag(&pos, &tag) || tag.closing))
            continue;
        if (!attribute(&tag, "start", value, sizeof value))
            continue; /* no start attribute: the compiled default stays */
        if (!format->start_lists) {
            int index;
            ScalarRef first = format->scalar(vr, 0);
            VarKind kind = start_kind(first, &index);
            if (!parse_double(value, &start)) {
                layer_log_error(how->log, "%s: %s: start value '%s' of '%s' is not a finite number",
                                how->function, path, value, layer_var_name(first));
                return 1;
            }
            if (kind == VAR_INPUT)
                u_start[index] = start;
            else if (kind == VAR_PARAMETER)
                p_start[index] = start;
            continue;
        }
        list = value;
        for (k = 0; k < count; k++) {
            int index;
            ScalarRef scalar = format->scalar(vr, k);
            VarKind kind = start_kind(scalar, &index);
            got = next_number(&list, item, sizeof item, &start);
            if (got <= 0) {
                layer_log_error(how->log, "%s: %s: start value '%s' of '%s' is %s", how->function, path,
                            got < 0 ? item : value, layer_var_name(scalar),
                            got < 0 ? "not a finite number" : "missing (too few values)");
                return 1;
            }
            if (kind == VAR_INPUT)
                u_start[index] = start;
            else if (kind == VAR_PARAMETER)
                p_start[index] = start;
        }
        if (next_number(&list, item, sizeof item, &start) != 0) {
            layer_log_error(how->log, "%s: %s: more start values than the %d of value reference %lu",
                        how->function, path, count, vr);
            return 1;
        }
    }
    if (!token_seen) {
        layer_log_error(how->log, "%s: %s has no <fmiModelDescription %s=...>", how->function, path,
                    token_name);
        return 1;
    }
    return 0;
}

int layer_read_start_values(const Instantiation *how, double *u_start, double *p_start)
{
    char path[PATH_SIZE], raw[PATH_SIZE]; /* on the stack: instances may start in parallel */
    char *text;
    const char *used = path;
    int failed;
    if (!description_paths(how->resource_location, path, raw))
        return 0;
    text = read_file(path, how->allocate, how->release);
    if (!text && strcmp(path, raw) != 0) {
        text = read_file(raw, how->allocate, how->release);
        used = raw;
    }
    if (!text)
        return 0; /* no description beside the resources: the compiled defaults */
    failed = scan_description(text, used, how, u_start, p_start);
    how->release(text);
    return failed;
}

static int differs(double a, double b)
{
    return fabs(a - b) > 1e-12 * fmax(fabs(a), fabs(b));
}

int layer_bound_start_set(Instance *c, const char *function, const double *p_start,
                          double *p_set)
{
    int k;
    if (model_info.n_bound == 0)
        return 0;
    /* The bindings of the other start values, as the description states them (the generator
     * evaluates them outside C, so a last-bit difference is no choice). */
    if (model_info.bound_defaults(p_start, c->p_bound) != 0)
        return layer_fail(c, "%s: bound_defaults failed for the start values", function)
               != LAYER_OK;
    for (k = 0; k < model_info.n_bound; k++) {
        int j = model_info.bound[k];
        double binding = c->p_bound[k], start = p_start[j];
        if (!isfinite(binding))
            return layer_fail(c, "%s: bound_defaults returned %g for '%s' at the start values",
                              function, binding,
                              layer_var_name((ScalarRef)(2 * FMU_NX + FMU_NU + FMU_NY + j)))
                   != LAYER_OK;
        /* chosen: edited to a value its binding does not give; a start value left as built
         * (an editor changed only what it is bound to) keeps following the binding */
        p_set[k] = differs(binding, start) && differs(start, model_info.p_start[j]) ? 1.0 : 0.0;
    }
    return 0;
}
