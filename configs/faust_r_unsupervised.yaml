# FAUST_r, unsupervised: no ground truth is used in training. SURFMNet's bijectivity and
# orthogonality penalties on both maps, a light Laplacian commutativity, and the coupling of
# each functional map with the soft point map of the same features (src/fmap/coupling.h; the
# idea of ULRSSM, Cao et al. 2023). Train tr_reg_000–079, test the 190 pairs of tr_reg_080–099.
# Paths are relative to the directory dfm runs in (the repository root).
#
# Measured here (README "Results on FAUST_r"): mean 5.77, median pair 3.92 after 2,500 steps
# (42 min on one core of the shared machine). Does NOT meet the 4.0 target: one test shape
# (tr_reg_087) comes out left-right flipped against the 19 others; the other 171 pairs average 3.94.
data:
  dir: ../shared/data/FAUST_r
  train_list: train.txt
  test_list: test.txt
model:                 # DiffusionNet reference defaults
  width: 128
  n_blocks: 4
  mlp_hidden: 128
  dropout: 0.5
  out_features: 128
  k_eig: 128
  input: xyz
fmap:
  k: 30
  mu: 1.0e-3
  mask: laplacian
  both_directions: true
loss:
  type: unsupervised
  w_bij: 1.0           # ULRSSM's weights for the two SURFMNet terms
  w_orth: 1.0
  w_lap: 1.0e-3        # raw eigenvalues: the term is 1e3-1e4, so this is a light push
  w_pre: 0             # descriptor commutativity off (tried last session: 10.6 mean after 800 steps)
  w_couple: 1.0        # FM vs the features' soft point map, 1000 vertices sampled per shape per step
  tau: 0.07
  couple_samples: 1000
  w_orient: 0          # orientation operators of fixed WKS: 0.1 / 0.3 / 1 all flipped tr_reg_088 and
                       # tr_reg_098 instead (means 8.7 / 16.7 / 10.5; medians 3.29 / 5.31 / 3.86)
optim:
  type: adam
  lr: 1.0e-3
  schedule: cosine
  min_lr: 1.0e-5
train:
  steps: 2500
  checkpoint_every: 500
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_unsupervised
  augment: true        # FAUST_r is upright: rotations about the up axis only, so xyz carries
  augment_axis: y      # "up" but not the heading (without augmentation two test shapes turned
                       # out flipped: mean 11.3 after 1,000 steps)
eval:
  zoomout: ""          # ZoomOut is opt-in: dfm eval ... --zoomout 30:100
