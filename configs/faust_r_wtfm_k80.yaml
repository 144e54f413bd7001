# FAUST_r, unsupervised WTFM (configs/faust_r_wtfm.yaml: WKS input, the WTFM layer at 5 Meyer
# scales, only the Sinkhorn loss) with an 80 x 80 functional map instead of the paper's 50 x 50,
# and a cosine schedule over 4000 steps.
# Why k = 80: every model that reads its point map off C is bounded by the map of the
# ground-truth C at the same k (bench/run fmap_floor: 1.52 at k = 50, 1.07 at k = 80 on FAUST_r
# test pairs, against 0.38 for the ground-truth vertex map), and the k = 50 model sat 0.6 above
# its floor. Chosen on validation (tr_reg_070-079, 45 pairs): see README "Results on FAUST_r".
# Train tr_reg_000-069, test the 190 pairs of tr_reg_080-099. Paths are relative to the
# repository root.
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
  k: 80                # the paper: 50 (its Table 6); 80 measured better here (header)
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
  schedule: cosine     # to 0 at the last step (the constant-lr run collapsed at its end)
train:
  steps: 4000
  checkpoint_every: 500
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_wtfm_k80
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
