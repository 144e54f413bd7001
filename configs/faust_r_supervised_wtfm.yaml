# FAUST_r, supervised (‖C − C_gt‖², C_gt from the ground-truth correspondences) through the WTFM
# layer of seed paper 004 (5 Meyer scales, k = 50; configs/faust_r_wtfm.yaml has the layer's
# notes). The recipe of configs/faust_r_supervised.yaml otherwise. Train tr_reg_000–069, validate on
# the 45 pairs of tr_reg_070–079, test the 190 pairs of tr_reg_080–099. Shipped:
# checkpoints/faust_r_supervised_wtfm.safetensors (this config with --set train.threads=1, seed 1),
# best at step 3000: validation 2.058, test 4.429 (tr_reg_092's pairs fail; the other 171: 2.193).
# Paths are relative to the directory dfm runs in (the repository root).
data:
  dir: ../shared/data/FAUST_r
  train_list: train.txt
  test_list: test.txt
  val_last: 10         # tr_reg_070–079 held out of training for validation (45 pairs)
model:                 # DiffusionNet reference defaults
  width: 128
  n_blocks: 4
  mlp_hidden: 128
  dropout: 0.5
  out_features: 128
  k_eig: 128
  input: wks           # 128 energies, intrinsic (HKS 16 gave 2.684 after 1,600 steps, xyz with up-axis
  n_descr: 128         # rotations 2.784 after 3,000)
fmap:
  k: 50
  mu: 1.0e-3
  mask: laplacian
  both_directions: true
  layer: wtfm
  wtfm_scales: 5
  wtfm_solve: paper
loss:
  type: supervised
optim:
  type: adam
  lr: 1.0e-3
  schedule: cosine
  min_lr: 1.0e-5
train:
  steps: 3000          # 15.5 min here on 2 shared cores (0.31 s/step)
  checkpoint_every: 200
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_supervised_wtfm
  augment: true
eval:
  every: 250           # validation error on the 45 pairs every 250 steps: loss.csv, loss.png, best.safetensors
  zoomout: ""           # ZoomOut is opt-in: dfm eval ... --zoomout 30:100 (about 10-20 s per pair here)
