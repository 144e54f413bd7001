// The inference forward against the training graph's forward in double: the float test's
// body (test_diffusion_net_inference.c) compiled against dfm_learn_f64. The double build does
// not link dfm_train, so the demo-creature generator is compiled in here.
#include "train/demo_data.c"
#include "train/fsutil.c"

#include "test_diffusion_net_inference.c"
