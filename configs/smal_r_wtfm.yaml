# SMAL_r (non-isometric animals), unsupervised, the WTFM paper's setup (seed paper 004, §5.1.3):
# as configs/faust_r_wtfm.yaml but with ONE wavelet scale, as the paper uses on SMAL ("this
# dataset is mostly non-isometric ... this test sets the scale number s = 1"). With one Meyer
# kernel (1 on the whole spectrum) the WTFM layer is exactly the plain least-squares layer
# (src/fmap/wtfm_layer.h), so what remains of the method here is the Sinkhorn alignment loss.
# fmap.mu = 1e-3 instead of the paper's 0, as in configs/faust_r_wtfm.yaml (measured there).
# Optimiser as the paper: Adam, lr 1e-3, constant. Train: train.txt minus its last 6 shapes (26
# shapes, 650 ordered pairs; 3000 steps, 4.6 epochs, best.safetensors chosen on validation);
# validation: those 6 (15 pairs, every 250 steps); test: the 136 pairs of the 17 test shapes.
# Paths are relative to the repository root.
# At inference the shipped checkpoint solves its map at k = 80 (eval.fmap_k, set after training
# with `dfm set-eval checkpoints/smal_r_wtfm.safetensors --set eval.fmap_k=80`; chosen on validation:
# 4.488 against 4.730 at fmap.k = 50 and 4.605 at 128, on the 15 validation pairs;
# README "The map's size at inference"). Not set here, so that retraining validates
# and picks its best step exactly as the shipped run did.
data:
  dir: ../shared/data/SMAL_r
  train_list: train.txt
  test_list: test.txt
  val_last: 6
model:
  width: 128
  n_blocks: 4
  mlp_hidden: 128
  dropout: 0.5
  out_features: 128
  k_eig: 128
  input: wks
  n_descr: 128
fmap:
  k: 50
  mu: 1.0e-3
  mask: laplacian
  both_directions: true
  layer: wtfm
  wtfm_scales: 1       # the paper's s = 1 on SMAL
  wtfm_solve: paper
loss:
  type: unsupervised
  w_bij: 0
  w_orth: 0
  w_lap: 0
  w_pre: 0
  w_couple: 0
  w_orient: 0
  w_sinkhorn: 1.0
  sinkhorn_eps: 0.02
  sinkhorn_iters: 10
  sinkhorn_samples: 500
optim:
  type: adam
  lr: 1.0e-3
  schedule: constant
train:
  steps: 3000
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/smal_r_wtfm
  augment: false
eval:
  every: 250
  zoomout: ""
