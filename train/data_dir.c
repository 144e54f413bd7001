// Where a dataset directory is: see data_dir.h.
#include "train/data_dir.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "train/fsutil.h"

int data_dir_resolve(char *out, size_t n, const char *dir, DfmError *err) {
    if ((size_t)snprintf(out, n, "%s", dir) >= n) return dfm_error_set(err, "dataset '%.200s...': path too long", dir);
    if (!*dir || fs_is_dir(dir)) return 0;
    // The last component, without trailing slashes: "../shared/data/FAUST_r/" -> "FAUST_r".
    size_t end = strlen(dir);
    while (end > 0 && dir[end - 1] == '/') end--;
    size_t begin = end;
    while (begin > 0 && dir[begin - 1] != '/') begin--;
    if (begin == end || (end - begin == 1 && dir[begin] == '.') ||
        (end - begin == 2 && dir[begin] == '.' && dir[begin + 1] == '.'))
        return 0;  // "/", ".", "..": no name to look up
    const char *base = getenv("DFM_DATA");
    if (!base || !*base) base = DATA_DIR_DEFAULT;
    char found[4096];
    int len = snprintf(found, sizeof found, "%s/%.*s", base, (int)(end - begin), dir + begin);
    if (len < 0 || (size_t)len >= sizeof found || (size_t)len >= n)
        return dfm_error_set(err, "dataset '%.200s': $DFM_DATA/%.*s is too long a path", dir, (int)(end - begin),
                             dir + begin);
    if (!fs_is_dir(found)) return 0;
    memcpy(out, found, (size_t)len + 1);
    return 1;
}
