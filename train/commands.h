// Subcommands of the dfm program. Each returns the process exit code
// (0 ok, 1 failure with a message printed, 2 usage error).
#ifndef DFM_TRAIN_COMMANDS_H
#define DFM_TRAIN_COMMANDS_H
int cmd_train(int argc, char **argv);
int cmd_eval(int argc, char **argv);
int cmd_match(int argc, char **argv);
int cmd_precompute(int argc, char **argv);
int cmd_transfer(int argc, char **argv);
int cmd_demo_data(int argc, char **argv);
int cmd_perturb(int argc, char **argv);
int cmd_inspect(int argc, char **argv);
int cmd_set_eval(int argc, char **argv);
#endif
