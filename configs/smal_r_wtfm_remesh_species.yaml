# SMAL_r, unsupervised WTFM with remeshing augmentation as configs/smal_r_wtfm_remesh.yaml (the
# training shapes in three triangulations, cosine schedule over 3000 steps), on the validation split
# with one shape per species of configs/smal_r_wtfm_species.yaml (grazing, timthumb, lion6,
# wolf_alph2, hippo_walking, muybridge_132_133_07; original and anisotropic, 66 pairs), made by
#   VAL="grazing timthumb lion6 wolf_alph2 hippo_walking muybridge_132_133_07" \
#     bash tools/make_remesh_mix.sh ../shared/data/SMAL_r runs/augdata/smal_r_species_mix
# Paths are relative to the repository root.
data:
  dir: runs/augdata/smal_r_species_mix   # made by tools/make_remesh_mix.sh (VAL=..., above)
  train_list: train.txt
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
  out_dir: runs/smal_r_wtfm_remesh_species
  augment: false
eval:
  every: 250
  zoomout: ""
