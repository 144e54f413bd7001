# FAUST_r, unsupervised, the WTFM paper's setup (seed paper 004, §4-5; Liu et al., CGF 2022):
# DiffusionNet on WKS input, the WTFM layer (src/fmap/wtfm_layer.h: the features' spectral
# manifold wavelet transform at 5 Meyer scales preserved by C, the paper's Eq. 8) on the first
# 50 eigenpairs, and only the paper's loss: the Sinkhorn alignment of the spectral embeddings
# (src/fmap/sinkhorn_loss.h, Eq. 10; eps 0.02 relative to the mean squared distance and 10
# iterations, as the authors' code), on both maps.
# One change from the paper: its layer has no regulariser (fmap.mu = 0). Measured here (same
# seed and pairs, 6 test pairs, README "WTFM"): with mu = 0 the k = 50 least squares is so ill-
# conditioned that 300 steps did not learn (error 26.8 -> 30.4); with GeomFmaps' Laplacian
# term at mu = 1e-3 the error went 11.4 -> 4.2 in 150 steps. The paper's exact layer:
# --set fmap.mu=0.
# Optimiser as the paper: Adam, lr 1e-3, constant (the authors train 1 epoch of the 6320 ordered
# pairs of 80 shapes; 3000 steps here, the budget of the other FAUST_r configs, so they compare).
# Differences from the authors' code: WKS with 128 energies (their code: 128; the paper's text
# says 120), the loss on 500 random vertices per shape per step instead of all ~5000 (a
# 5000 x 5000 Sinkhorn costs ~100x more; loss.sinkhorn_samples), both directions instead of one.
# Train tr_reg_000-069, validate on the 45 pairs of tr_reg_070-079 (every 250 steps:
# best.safetensors), test the 190 pairs of tr_reg_080-099. Shipped: checkpoints/faust_r_wtfm.safetensors,
# this config with --set train.threads=1 (seed 1), best at step 2750 (validation 2.111, test 2.195;
# the last step had collapsed to 10.6).
# Paths are relative to the directory dfm runs in (the repository root).
data:
  dir: ../shared/data/FAUST_r
  train_list: train.txt
  test_list: test.txt
  val_last: 10         # tr_reg_070-079 held out of training for validation (45 pairs)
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
  k: 50                # the paper's 50 eigenpairs (its Table 6)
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
  w_couple: 0
  w_orient: 0
  w_sinkhorn: 1.0
  sinkhorn_eps: 0.02   # the authors' exp(-d / (2 sigma^2)), sigma 0.1, d / mean(d)
  sinkhorn_iters: 10
  sinkhorn_samples: 500
optim:
  type: adam
  lr: 1.0e-3
  schedule: constant
train:
  steps: 3000
  checkpoint_every: 500
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_wtfm
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
