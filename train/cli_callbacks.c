#include "train/cli_callbacks.h"

#include <stdio.h>
#include <string.h>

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

int cli_on_off_option(const CliOption *o, const char *value, DfmError *err) {
    int *t = o->target;
    if (!strcmp(value, "on")) *t = 1;
    else if (!strcmp(value, "off")) *t = 0;
    else return dfm_error_set(err, "'%s': expected on or off", value);
    return 0;
}
