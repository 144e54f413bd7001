#include "train/cli_callbacks.h"

#include <stdio.h>

#include "train/config.h"
#include "viz/pair_image.h"

int cli_render_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    char name[64];
    snprintf(name, sizeof name, "--%s", o->name);
    return viz_parse_render_option(o->target, name, value) < 0 ? -1 : 0;
}

int cli_pointmap_option(const CliOption *o, const char *value, DfmError *err) {
    (void)err;
    return (*(int *)o->target = config_pointmap_parse(value)) < 0 ? -1 : 0;
}
