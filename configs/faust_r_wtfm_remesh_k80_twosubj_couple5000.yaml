# FAUST_r, unsupervised: configs/faust_r_wtfm_remesh_k80_twosubj_couple.yaml with its cosine
# schedule over 5000 steps instead of 1500 (the 1500-step fine-tune was best at its last step, the
# 3000-step one, configs/faust_r_wtfm_remesh_k80_twosubj_couple3000.yaml, at step 2750).
# train.init from checkpoints/faust_r_wtfm_remesh_k80_twosubj.safetensors (WTFM + Sinkhorn,
# remeshing augmentation, k = 80, the two-person validation split), Sinkhorn + the coupling of
# the functional maps and the features' soft point maps (loss.w_couple 1, ULRSSM's coupling,
# Cao et al. 2023), Adam 5e-4 cosine; the same data and split.
# Validation every 250 steps: 2.663, 2.677, 2.604, 2.593, 2.580, 2.539, 2.522, 2.533, 2.531,
# 2.510, 2.506, 2.485, 2.484, 2.470 @3500, 2.478, 2.477, 2.471, 2.478, 2.478, 2.478 @5000
# (1500 steps: 2.609; 3000 steps: 2.515; README "A validation split with two people").
# Shipped: checkpoints/faust_r_wtfm_remesh_k80_twosubj_couple5000.safetensors = best.safetensors
# of this config (seed 1, 1 thread, run with out_dir runs/couple_ft5000), step 3500; test 1.853,
# aniso 2.606, decimate 2.094, noise 2.022.
# Data: as configs/faust_r_wtfm_remesh_k80_twosubj.yaml. Paths are relative to the repository root.
data:
  dir: runs/augdata/faust_r_remesh_mix2   # tools/make_remesh_mix.sh, as in configs/faust_r_wtfm_remesh_k80_twosubj.yaml
  train_list: train.txt
  test_list: test.txt
  val_list: val.txt    # tr_reg_060-064 and 075-079, original and anisotropic (190 pairs), never trained on
model:                 # DiffusionNet reference defaults (the authors': C_width 128, 4 blocks, C_out 128)
  width: 128
  n_blocks: 4
  mlp_hidden: 128
  dropout: 0.5
  out_features: 128
  k_eig: 128
  input: wks
  n_descr: 128
fmap:
  k: 80                # the paper: 50; 80 here (configs/faust_r_wtfm_k80.yaml, bench/run fmap_floor)
  mu: 1.0e-3           # GeomFmaps' Laplacian term (the paper: 0; see above); the same as geomfmaps' default
  mask: laplacian
  both_directions: true
  layer: wtfm
  wtfm_scales: 5       # Nf = 5 (the paper's Fig. 6)
  wtfm_solve: paper    # Eq. 8; "lstsq" is the exact minimiser of Eq. 5
loss:
  type: unsupervised
  w_bij: 0             # the paper uses no SURFMNet term
  w_orth: 0
  w_lap: 0
  w_pre: 0
  w_couple: 1.0        # the coupling term (tau and couple_samples: their defaults, 0.07 and 1000)
  w_orient: 0
  w_sinkhorn: 1.0
  sinkhorn_eps: 0.02   # the authors' exp(-d / (2 sigma^2)), sigma 0.1, d / mean(d)
  sinkhorn_iters: 10
  sinkhorn_samples: 500
optim:
  type: adam
  lr: 5.0e-4
  schedule: cosine     # to 0 at the last step (the constant-lr run collapsed at its end)
train:
  steps: 5000
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_wtfm_remesh_k80_twosubj_couple5000
  init: checkpoints/faust_r_wtfm_remesh_k80_twosubj.safetensors   # the network fine-tuned
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
