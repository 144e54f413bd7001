# FAUST_r, unsupervised: no ground truth is used in training. SURFMNet's bijectivity and
# orthogonality penalties on both maps, a light Laplacian commutativity, the coupling of each
# functional map with the soft point map of the same features (src/fmap/coupling.h; the idea
# of ULRSSM, Cao et al. 2023), and the orientation-preserving term of Ren et al. 2018 with
# fixed WKS operators. Input WKS (intrinsic): left and right are told apart only by the surface
# orientation, which DiffusionNet's gradient features see and the orientation term fixes.
# Train tr_reg_000–069, validate on the 45 pairs of tr_reg_070–079 (choose variants there), test
# the 190 pairs of tr_reg_080–099. (The shipped checkpoints predate the split: trained on 000–079.)
# Retrained under the split (seed 1, 1 thread), this recipe mirrored: validation 13.1 at step 250,
# then 20.3 (16 of 45 pairs flipped); configs/faust_r_wtfm.yaml is the recommended unsupervised model.
# Paths are relative to the directory dfm runs in (the repository root).
#
# Measured here: README "Results on FAUST_r".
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
  input: wks           # 128 energies; xyz input flipped one or two test shapes in every run
  n_descr: 128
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
  w_orient: 0.1        # Σ_f ‖C O^x_f − O^y_f C‖² over 20 fixed WKS orientation operators (unit norm):
                       # the unsupervised terms cannot tell a map from its mirror image; this can
  orient_wks: strided  # the descriptors as this model was trained: rows of model.k_eig entries read
                       # with a stride of fmap.k (the default first_k reads the first fmap.k eigenpairs)
optim:
  type: adam
  lr: 1.0e-3
  schedule: cosine
  min_lr: 1.0e-5
train:
  steps: 3000
  checkpoint_every: 500
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_unsupervised
  augment: false       # WKS is rotation invariant
eval:
  every: 250           # validation error on the 45 pairs every 250 steps: loss.csv, loss.png, best.safetensors
  zoomout: ""          # ZoomOut is opt-in: dfm eval ... --zoomout 30:100
