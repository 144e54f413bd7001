# SMAL_r, unsupervised WTFM with an 80 x 80 functional map, fine-tuned from the network of
# checkpoints/smal_r_wtfm_species.safetensors (configs/smal_r_wtfm_species.yaml: k = 50, the
# species validation split, best at step 1000) with train.init: the same data, split and loss,
# fmap.k 80, Adam 5e-4 with a cosine schedule over 1500 steps. From random weights at k = 80
# the Sinkhorn loss learns slowly (validation 34.8 @250, 26.5 @500, 14.2 @750); from the k = 50
# network, 5.33 @250. The point map of the ground-truth C is 3.70 at k = 50 and 3.55 at k = 80
# on the test pairs (bench/run fmap_floor --data ../shared/data/SMAL_r).
# Shipped: checkpoints/smal_r_wtfm_species_k80.safetensors = best.safetensors of this config
# (seed 1, 1 thread), step 750, validation 4.965 (the k = 50 model: 5.134); test 3.904.
# Data: as configs/smal_r_wtfm_species.yaml. Paths are relative to the repository root.
data:
  dir: runs/augdata/smal_r_species_mix   # tools/make_remesh_mix.sh, as in configs/smal_r_wtfm_species.yaml
  train_list: train_orig.txt   # originals only, then the validation shapes
  test_list: test.txt
  val_list: val.txt    # one shape per species, original and anisotropic (66 pairs)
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
  k: 80                # the k = 50 network, fine-tuned (train.init)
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
  lr: 5.0e-4
  schedule: cosine
train:
  steps: 1500
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/smal_r_wtfm_species_k80
  init: checkpoints/smal_r_wtfm_species.safetensors   # the k = 50 model
  augment: false
eval:
  every: 250
  zoomout: ""
