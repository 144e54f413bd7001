# SMAL_r, unsupervised WTFM (configs/smal_r_wtfm.yaml: one wavelet scale, the Sinkhorn loss) with
# remeshing augmentation, as configs/faust_r_wtfm_remesh.yaml: the 26 training shapes in three
# triangulations each (SMAL_r's own, anisotropically remeshed, decimated to 2-3k vertices; 78
# shapes, random pairs across versions), made by
#   N_TRAIN=26 bash tools/make_remesh_mix.sh ../shared/data/SMAL_r runs/augdata/smal_r_remesh_mix
# Chosen on validation pairs among the last 6 shapes of train.txt in their original and
# anisotropic versions (12 shapes, 66 pairs), never trained on in any version; test: the 136 pairs
# of the 17 test shapes (SMAL_r's own meshes).
# Two changes from smal_r_wtfm.yaml: the data, and a cosine schedule over the 3000 steps.
# Shipped as checkpoints/smal_r_wtfm_remesh.safetensors (best.safetensors, --set train.threads=1,
# seed 1): step 1500, validation 4.091 (original pairs 3.459, anisotropic 4.481, mixed 4.191;
# smal_r_wtfm.safetensors on the same pairs: 7.850 = 4.730 / 6.486 / 9.718); validation then rose
# to 6.1 by step 3000. But on the test pairs it scores 13.95 against smal_r_wtfm's 4.882: it fails
# on the two test hippos (47 against 9.2; the other 105 pairs 3.74 against 3.54). No hippo is among
# the 6 validation shapes, so the validation split could not see it (README "Results on SMAL_r").
# Paths are relative to the repository root.
data:
  dir: runs/augdata/smal_r_remesh_mix   # made by tools/make_remesh_mix.sh
  train_list: train.txt
  test_list: test.txt
  val_list: val.txt    # the last 6 of train.txt, original and anisotropic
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
  schedule: cosine
train:
  steps: 3000
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/smal_r_wtfm_remesh
  augment: false
eval:
  every: 250
  zoomout: ""
