# FAUST_r, unsupervised WTFM with remeshing augmentation and an 80 x 80 functional map
# (configs/faust_r_wtfm_remesh_k80.yaml) on a validation split with two people: half the poses of
# subject 6 (tr_reg_060-064) and half of subject 7 (tr_reg_075-079), original and anisotropic
# (190 pairs, 100 of them between the two people). The split of tr_reg_070-079 is one person
# in ten poses, so its validation never saw a pair of two people, which is what every FAUST_r
# test pair between tr_reg_08x and tr_reg_09x is (README "The map's size at inference").
# 4000 steps instead of 2000 (the training set is three times the unaugmented one; the k = 80
# model without augmentation was best at step 3750 of 4000). The data:
#   VAL="tr_reg_060 tr_reg_061 tr_reg_062 tr_reg_063 tr_reg_064 tr_reg_075 tr_reg_076 tr_reg_077 \
#     tr_reg_078 tr_reg_079" bash tools/make_remesh_mix.sh ../shared/data/FAUST_r \
#     runs/augdata/faust_r_remesh_mix2
# Shipped: checkpoints/faust_r_wtfm_remesh_k80_twosubj.safetensors = best.safetensors of this config
# (seed 1, 1 thread), step 2500, validation 2.718; test 2.023, aniso 2.769. Fine-tuned further by
# configs/faust_r_wtfm_remesh_k80_twosubj_couple.yaml. Paths are relative to the repository root.
data:
  dir: runs/augdata/faust_r_remesh_mix2   # made by tools/make_remesh_mix.sh (VAL=..., above)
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
  out_dir: runs/faust_r_wtfm_remesh_k80_twosubj
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
