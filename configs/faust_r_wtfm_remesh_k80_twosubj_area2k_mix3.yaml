# FAUST_r, unsupervised: configs/faust_r_wtfm_remesh_k80_twosubj_area2k_again2.yaml (a fourth round
# from ..._area2k_again) on five versions of each training shape instead of three: a second
# anisotropic remeshing (seed 12: other dense sides and vertex counts) and a noisy copy (seed 11);
# the validation pairs unchanged. The data:
#   VAL="tr_reg_060 tr_reg_061 tr_reg_062 tr_reg_063 tr_reg_064 tr_reg_075 tr_reg_076 tr_reg_077 \
#     tr_reg_078 tr_reg_079" EXTRA="aniso:12:aniso2_ noise:11:noise_" bash tools/make_remesh_mix.sh \
#     ../shared/data/FAUST_r runs/augdata/faust_r_remesh_mix3
# Validation every 250 steps: 2.342, 2.353, 2.322, 2.315, 2.315 @1250, 2.321, 2.320, 2.321 (one person 2.063,
# two 2.542; original 2.021, anisotropic 2.603, mixed 2.317): no better than the same round on three
# versions (2.313). Test (best @1250): 1.754, aniso 2.466, decimate 2.013, noise 1.905. Config only.
data:
  dir: runs/augdata/faust_r_remesh_mix3   # tools/make_remesh_mix.sh with EXTRA="aniso:12:aniso2_ noise:11:noise_"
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
  lr: 2.5e-4
  schedule: cosine     # to 0 at the last step (the constant-lr run collapsed at its end)
train:
  steps: 2000
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_wtfm_remesh_k80_twosubj_area2k_mix3
  init: checkpoints/faust_r_wtfm_remesh_k80_twosubj_area2k_again.safetensors   # the network fine-tuned
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
  fmap_mu: 1.0e-4
  fmap_symmetric: true
