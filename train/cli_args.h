// The command-line parser of every dfm command: one table of options per command, parsed with
// getopt_long, and the --help text generated from the same table (so it lists every option).
//
// A command describes itself with a CliCommand (name, synopsis, text, options, positional
// arguments) and calls cli_parse. Each CliOption names its long form (--name), an optional
// short form (-v), what its value is and where the parsed value goes (target). One rule for
// numbers (cli_parse_int / cli_parse_real: strtol / strtod with errno and end checks, the
// allowed range in the message) and one for ZoomOut ranges (fmap_zoomout_range_parse, the rule of
// the config's eval.zoomout too).
//
// Messages go to stderr as "dfm NAME: --opt needs WHAT (got 'VALUE')"; a usage error returns
// exit code 2, --help prints the help to stdout and returns 0.
//
// Known limits: long options must be spelled out (getopt_long's abbreviations are refused, so
// a new option never changes what an old command line means); getopt keeps its state in
// globals (optind, optarg), reset by every cli_parse call: do not parse from two threads.
#ifndef DFM_TRAIN_CLI_ARGS_H
#define DFM_TRAIN_CLI_ARGS_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "core/error.h"

typedef enum CliKind {
    CLI_FLAG,    // no value: *(bool *)target = true
    CLI_UNSET,   // no value: *(bool *)target = false (e.g. --no-shuffle)
    CLI_STRING,  // *(const char **)target = the value, which must not be empty
    CLI_INT,     // *(int *)target, an integer in [lo, hi]
    CLI_U64,     // *(uint64_t *)target, an integer in [lo, hi] (hi up to 2^64 - 1 as a double: use 0 for "any")
    CLI_REAL,    // *(double *)target, a finite number in [lo, hi]
    CLI_KRANGE,  // *(CliKRange *)target: K0:K1 (fmap_zoomout_range_parse) or "none"
    CLI_PAIR,    // two values, neither an option: (const char *[2]) target
    CLI_CALL,    // call(option, value, err); value NULL when metavar is NULL (no value)
} CliKind;

// A ZoomOut range from the command line.
typedef struct CliKRange {
    bool given;  // the option appeared
    bool none;   // "none": no ZoomOut (k0 = k1 = 0)
    int k0, k1;  // 2 <= k0 <= k1 <= FMAP_ZOOMOUT_K_MAX when given and not none
} CliKRange;

typedef struct CliOption CliOption;
struct CliOption {
    const char *name;     // the long form without "--", e.g. "zoomout"
    char short_name;      // e.g. 'v' for -v, or 0
    CliKind kind;
    void *target;         // see CliKind
    const char *metavar;  // the value's name in the help ("K0:K1"); NULL: the option takes no value
    const char *help;     // the help text, lines separated by '\n' (no trailing newline)
    double lo, hi;        // CLI_INT, CLI_U64, CLI_REAL: the allowed range (inclusive)
    bool open;            // CLI_REAL: the range excludes lo and hi
    const char *what;     // the value in messages ("a checkpoint file"); NULL: made from kind and range
    int (*call)(const CliOption *opt, const char *value, DfmError *err);  // CLI_CALL: 0, or -1 with err set
    bool *given;          // if not NULL, set true when the option appears
};

typedef struct CliCommand {
    const char *name;      // "eval" (messages say "dfm eval: ...")
    const char *synopsis;  // after "usage: dfm NAME ", e.g. "CHECKPOINT [options]"
    const char *about;     // paragraphs printed before the options (may be NULL)
    const CliOption *options;
    int n_options;
    const char *notes;     // text printed after the options (may be NULL)
    int max_pos;           // at most this many positional arguments (-1: any number)
    const char *pos_names; // the positional arguments in messages, e.g. "SRC TGT"
    const char *program;   // what runs the command, before its name in messages and usage
                           // ("bench/run" for a benchmark); NULL: "dfm"
} CliCommand;

#define CLI_CONTINUE (-1)

// Parses argv[1..argc-1] (argv[0] is the command name; argv is permuted by getopt, positional
// arguments may stand anywhere; "--" ends the options).
// Outputs: pos (capacity cmd->max_pos, or argc when max_pos is -1) the positional arguments in order, *n_pos their number; the
//          options' targets.
// Returns CLI_CONTINUE to run the command, else the exit code: 0 after --help (printed to
//          stdout), 2 after a usage error (message and a pointer to --help on stderr).
int cli_parse(const CliCommand *cmd, int argc, char **argv, const char **pos, int *n_pos);

// The help text: usage line, about, every option of the table (and -h, --help), notes.
void cli_print_help(FILE *f, const CliCommand *cmd);

// Every option of the table on wrapped lines indented by `indent` spaces ("--k K, --out MAP, ...").
// cli_parse prints it to stdout for the option --help-brief (not listed: dfm --help asks every
// command for it, so the program's help lists every option of every command).
void cli_print_brief(FILE *f, const CliCommand *cmd, int indent);

// Prints "dfm NAME: MESSAGE\n" and "Run 'dfm NAME --help' for the options.\n" to stderr;
// returns 2 (the usage exit code) for `return cli_usage_error(...)`.
int cli_usage_error(const CliCommand *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

// The one numeric rule. Inputs: s the text; [lo, hi] the allowed range (inclusive).
// Outputs: *out. Returns 0, or -1 (out untouched) for text that is not entirely a number (strtol /
// strtod end check), overflows (errno), is not finite, or lies outside [lo, hi].
int cli_parse_int(const char *s, long lo, long hi, int *out);
int cli_parse_u64(const char *s, uint64_t lo, uint64_t hi, uint64_t *out);
int cli_parse_real(const char *s, double lo, double hi, double *out);

#endif
