// The command-line parser: see cli_args.h.
#include "train/cli_args.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "fmap/zoomout_range.h"

#define CLI_MAX_OPTIONS 64

int cli_parse_int(const char *s, long lo, long hi, int *out) {
    if (!s || !*s || isspace((unsigned char)*s)) return -1;
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || *end || v < lo || v > hi) return -1;
    *out = (int)v;
    return 0;
}

int cli_parse_u64(const char *s, uint64_t lo, uint64_t hi, uint64_t *out) {
    if (!s || !isdigit((unsigned char)*s)) return -1;  // strtoull takes "-1" as 2^64 - 1
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end || v < lo || v > hi) return -1;
    *out = (uint64_t)v;
    return 0;
}

int cli_parse_real(const char *s, double lo, double hi, double *out) {
    if (!s || !*s || isspace((unsigned char)*s)) return -1;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || *end || !isfinite(v) || !(v >= lo && v <= hi)) return -1;
    *out = v;
    return 0;
}

// "-v", "--out": an option (a lone "-" is a value, e.g. stdin).
static bool is_option(const char *a) { return a[0] == '-' && a[1] != '\0'; }

// The value in messages: opt->what, or one made from the kind and the range.
static void describe_value(char *buf, size_t n, const CliOption *o) {
    if (o->what) {
        snprintf(buf, n, "%s", o->what);
        return;
    }
    switch (o->kind) {
    case CLI_INT:
    case CLI_U64:
        if (o->hi >= 1e9 || (o->kind == CLI_U64 && o->hi <= 0)) snprintf(buf, n, "an integer >= %.0f", o->lo);
        else snprintf(buf, n, "an integer in [%.0f, %.0f]", o->lo, o->hi);
        break;
    case CLI_REAL:
        if (o->hi >= 1e12) snprintf(buf, n, "a number %s %g", o->open ? ">" : ">=", o->lo);
        else snprintf(buf, n, "a number in %c%g, %g%c", o->open ? '(' : '[', o->lo, o->hi, o->open ? ')' : ']');
        break;
    case CLI_KRANGE: snprintf(buf, n, "%s, or none", FMAP_ZOOMOUT_RANGE_RULE); break;
    default: snprintf(buf, n, "%s", o->metavar ? o->metavar : "a value"); break;
    }
}

static const char *cli_program(const CliCommand *cmd) { return cmd->program ? cmd->program : "dfm"; }

int cli_usage_error(const CliCommand *cmd, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    fprintf(stderr, "%s %s: %s\nRun '%s %s --help' for the options.\n", cli_program(cmd), cmd->name, msg,
            cli_program(cmd), cmd->name);
    return 2;
}

// One option with its value (NULL for options without one). Returns 0, or 2 with a message.
static int apply(const CliCommand *cmd, const CliOption *o, const char *value, int argc, char **argv) {
    char what[256];
    describe_value(what, sizeof what, o);
    if (o->given) *o->given = true;
    const char *v = value ? value : "";
    int bad = 0;
    switch (o->kind) {
    case CLI_FLAG: *(bool *)o->target = true; break;
    case CLI_UNSET: *(bool *)o->target = false; break;
    case CLI_STRING:
        bad = !*v;
        if (!bad) *(const char **)o->target = value;
        break;
    case CLI_INT: bad = cli_parse_int(v, (long)o->lo, (long)o->hi, (int *)o->target); break;
    case CLI_U64: {
        uint64_t hi = o->hi <= 0 ? UINT64_MAX : (uint64_t)o->hi;
        bad = cli_parse_u64(v, (uint64_t)o->lo, hi, (uint64_t *)o->target);
        break;
    }
    case CLI_REAL: {
        double x;
        bad = cli_parse_real(v, o->lo, o->hi, &x) || (o->open && (x == o->lo || x == o->hi));
        if (!bad) *(double *)o->target = x;
        break;
    }
    case CLI_KRANGE: {
        CliKRange *r = o->target;
        DfmError e = {0};
        r->given = true;
        if (!strcmp(v, "none")) {
            r->none = true;
            r->k0 = r->k1 = 0;
        } else if (fmap_zoomout_range_parse(v, &r->k0, &r->k1, &e)) {
            return cli_usage_error(cmd, "--%s %s", o->name, e.msg);
        } else {
            r->none = false;
        }
        break;
    }
    case CLI_PAIR: {
        // The second value is the next argument, if it is not an option ("--gt A --out M" must
        // not take "--out" for a file and M for a mesh).
        const char **pair = o->target;
        bool first_ok = value && *value && !is_option(value);
        bool second_ok = first_ok && optind < argc && !is_option(argv[optind]);
        if (!second_ok) {
            if (first_ok) return cli_usage_error(cmd, "--%s needs %s (got only '%s')", o->name, what, value);
            return cli_usage_error(cmd, "--%s needs %s (got none)", o->name, what);
        }
        pair[0] = value;
        pair[1] = argv[optind++];  // getopt moves the skipped value before the positionals, as its own
        break;
    }
    case CLI_CALL: {
        DfmError e = {0};
        if (o->call(o, value, &e)) {
            if (e.failed) return cli_usage_error(cmd, "--%s %s", o->name, e.msg);
            bad = 1;
        }
        break;
    }
    }
    if (bad) return cli_usage_error(cmd, "--%s needs %s (got '%s')", o->name, what, v);
    return 0;
}

// The option as written on the command line was the full name (getopt_long also accepts
// abbreviations; dfm does not).
static bool spelled_out(const char *token, const char *name) {
    size_t n = strlen(name);
    return token[0] == '-' && token[1] == '-' && !strncmp(token + 2, name, n) &&
           (token[2 + n] == '\0' || token[2 + n] == '=');
}

int cli_parse(const CliCommand *cmd, int argc, char **argv, const char **pos, int *n_pos) {
    *n_pos = 0;
    if (cmd->n_options > CLI_MAX_OPTIONS) {
        fprintf(stderr, "%s %s: %d options, more than the parser's %d (raise CLI_MAX_OPTIONS)\n", cli_program(cmd), cmd->name,
                cmd->n_options, CLI_MAX_OPTIONS);
        return 2;
    }
    // The getopt tables: the command's options, then --help; the index is the option.
    struct option longs[CLI_MAX_OPTIONS + 3];
    char shorts[2 * CLI_MAX_OPTIONS + 8];
    int ns = 0;
    shorts[ns++] = ':';  // report a missing value as ':' (and print nothing ourselves)
    for (int i = 0; i < cmd->n_options; i++) {
        const CliOption *o = &cmd->options[i];
        longs[i] = (struct option){o->name, o->metavar ? required_argument : no_argument, NULL, 0};
        if (o->short_name) {
            shorts[ns++] = o->short_name;
            if (o->metavar) shorts[ns++] = ':';
        }
    }
    longs[cmd->n_options] = (struct option){"help", no_argument, NULL, 0};
    longs[cmd->n_options + 1] = (struct option){"help-brief", no_argument, NULL, 0};
    longs[cmd->n_options + 2] = (struct option){NULL, 0, NULL, 0};
    shorts[ns++] = 'h';
    shorts[ns] = '\0';

    optind = 0;  // full re-initialisation of getopt (glibc), for a second parse in one process
    opterr = 0;
    for (;;) {
        int li = -1;
        int c = getopt_long(argc, argv, shorts, longs, &li);
        if (c == -1) break;
        const char *token = argv[optind - 1];
        if (c == ':' || c == '?') {
            // A missing value or an unknown option: the token is the last one getopt looked at.
            const CliOption *o = NULL;
            for (int i = 0; i < cmd->n_options && !o; i++)
                if ((optopt && optopt == cmd->options[i].short_name) ||
                    (!optopt && spelled_out(token, cmd->options[i].name)))
                    o = &cmd->options[i];
            if (c == ':' && o) {
                char what[256];
                describe_value(what, sizeof what, o);
                return cli_usage_error(cmd, "--%s needs %s", o->name, what);
            }
            if (optopt && c == '?')
                return cli_usage_error(cmd, "unknown option '-%c'", optopt);
            return cli_usage_error(cmd, "unknown option '%s'", token);
        }
        const CliOption *o = NULL;
        if (c == 0 && li >= 0) {
            if (optarg && optarg == argv[optind - 1] && optind >= 2) token = argv[optind - 2];
            const char *name = li < cmd->n_options ? cmd->options[li].name : longs[li].name;
            if (!spelled_out(token, name)) {
                char given[64];
                snprintf(given, sizeof given, "%.*s", (int)strcspn(token, "="), token);
                return cli_usage_error(cmd, "unknown option '%s' (did you mean --%s?)", given, name);
            }
            if (li == cmd->n_options + 1) {
                cli_print_brief(stdout, cmd, 14);
                return 0;
            }
            if (li == cmd->n_options) c = 'h';
            else o = &cmd->options[li];
        } else if (c != 'h') {
            for (int i = 0; i < cmd->n_options && !o; i++)
                if (cmd->options[i].short_name == c) o = &cmd->options[i];
        }
        if (c == 'h') {
            cli_print_help(stdout, cmd);
            return 0;
        }
        if (!o) return cli_usage_error(cmd, "unknown option '%s'", token);
        int rc = apply(cmd, o, o->metavar ? optarg : NULL, argc, argv);
        if (rc) return rc;
    }
    for (int i = optind; i < argc; i++) {
        if (cmd->max_pos >= 0 && *n_pos == cmd->max_pos) {
            if (cmd->max_pos == 0) return cli_usage_error(cmd, "unexpected argument '%s'", argv[i]);
            return cli_usage_error(cmd, "too many arguments ('%s'): expected %s", argv[i], cmd->pos_names);
        }
        pos[(*n_pos)++] = argv[i];
    }
    return CLI_CONTINUE;
}

// Writes `text` with every line after the first indented by `indent` spaces.
static void print_indented(FILE *f, const char *text, int indent) {
    for (const char *p = text; *p;) {
        const char *nl = strchr(p, '\n');
        int len = nl ? (int)(nl - p) : (int)strlen(p);
        fprintf(f, "%.*s\n", len, p);
        if (!nl) break;
        p = nl + 1;
        fprintf(f, "%*s", indent, "");
    }
}

void cli_print_help(FILE *f, const CliCommand *cmd) {
    enum { COL = 24 };
    fprintf(f, "usage: %s %s %s\n", cli_program(cmd), cmd->name, cmd->synopsis);
    if (cmd->about) fprintf(f, "\n%s\n", cmd->about);
    fprintf(f, "\noptions:\n");
    for (int i = 0; i <= cmd->n_options; i++) {
        const CliOption *o = i < cmd->n_options ? &cmd->options[i] : NULL;
        char spec[128];
        if (o) {
            int n = 0;
            if (o->short_name) n += snprintf(spec + n, sizeof spec - (size_t)n, "-%c, ", o->short_name);
            n += snprintf(spec + n, sizeof spec - (size_t)n, "--%s", o->name);
            if (o->metavar) snprintf(spec + n, sizeof spec - (size_t)n, " %s", o->metavar);
        } else {
            snprintf(spec, sizeof spec, "-h, --help");
        }
        const char *help = o ? (o->help ? o->help : "") : "this text";
        if ((int)strlen(spec) + 2 > COL - 2) fprintf(f, "  %s\n%*s", spec, COL, "");
        else fprintf(f, "  %-*s", COL - 2, spec);
        print_indented(f, help, COL);
    }
    if (cmd->notes) fprintf(f, "\n%s\n", cmd->notes);
}

void cli_print_brief(FILE *f, const CliCommand *cmd, int indent) {
    enum { WIDTH = 100 };
    int col = 0;
    for (int i = 0; i < cmd->n_options; i++) {
        const CliOption *o = &cmd->options[i];
        char item[160];
        char shrt[8] = "";
        if (o->short_name) snprintf(shrt, sizeof shrt, "-%c, ", o->short_name);
        snprintf(item, sizeof item, "%s--%s%s%s%s", shrt, o->name, o->metavar ? " " : "", o->metavar ? o->metavar : "",
                 i + 1 < cmd->n_options ? "," : "");
        int len = (int)strlen(item);
        if (col > 0 && col + 1 + len > WIDTH) {
            fputc('\n', f);
            col = 0;
        }
        if (col == 0) col = fprintf(f, "%*s%s", indent, "", item);
        else col += fprintf(f, " %s", item);
    }
    if (col > 0) fputc('\n', f);
}
