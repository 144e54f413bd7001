# FAUST_r, unsupervised, from scratch with the final loss of the recommended model's lineage
# (configs/faust_r_wtfm_remesh_k80_twosubj_area2k_again.yaml): WTFM + Sinkhorn (samples by area) +
# the coupling term from step 0, one cosine schedule (Adam 1e-3) over 9000 steps, instead of the
# four rounds (2500 + 3500 + 1750 + 1000 steps, three restarts) that made the recommended model.
# Validated as shipped (eval.fmap_mu 1e-4, eval.fmap_symmetric) every 500 steps on the two-person
# split. Data: runs/augdata/faust_r_remesh_mix2 (configs/faust_r_wtfm_remesh_k80_twosubj.yaml).
# Validation every 500 steps: 2.781, 2.604, 2.459, 2.402, 2.406, 2.349, 2.334, 2.328, 2.330, 2.329,
# 2.327, 2.310, 2.302, 2.303, 2.299, 2.295 @8000, 2.300, 2.300 (one person 2.032, two 2.532; original
# 2.012, anisotropic 2.580, mixed 2.294): below the four rounds' 2.324 (and the fourth, 2.313), and
# already at 2.459 @1500. 95 min on one core (beside a second run for most of it), seed 1, 1 thread.
# Shipped: checkpoints/faust_r_wtfm_remesh_k80_twosubj_scratch_area.safetensors = best.safetensors of
# this config, step 8000 (it keeps eval.fmap_mu 1e-4, chosen again on validation: 3e-4 2.314, 3e-5
# 2.302); test 1.762, aniso 2.439, decimate 2.006, noise 1.909. The recommended unsupervised model
# for humans.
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
  sinkhorn_sampling: area   # samples drawn by vertex area, not uniformly over vertices (sinkhorn_loss.h)
optim:
  type: adam
  lr: 1.0e-3
  schedule: cosine     # to 0 at the last step (the constant-lr run collapsed at its end)
train:
  steps: 9000
  checkpoint_every: 500
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_wtfm_scratch_mix2
  augment: false       # WKS is rotation invariant
eval:
  every: 500
  zoomout: ""
  fmap_mu: 1.0e-4
  fmap_symmetric: true
