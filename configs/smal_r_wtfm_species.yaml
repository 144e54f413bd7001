# SMAL_r, unsupervised WTFM as configs/smal_r_wtfm.yaml (one wavelet scale, the Sinkhorn loss,
# Adam 1e-3 constant, 3000 steps), on a validation split with one shape per species: the last
# training shape of each of SMAL_r's five families in train.txt (horse grazing, cow timthumb, cat
# lion6, canid wolf_alph2, hippo hippo_walking) and the cat muybridge_132_133_07 of the old split
# (6 shapes, the data README's number), in their original and anisotropic versions (66 pairs).
# The old split (the last 6 of train.txt) had no hippo, and the model it chose failed on the test
# hippos (README "Results on SMAL_r"). The data: the split's lists of
#   VAL="grazing timthumb lion6 wolf_alph2 hippo_walking muybridge_132_133_07" \
#     bash tools/make_remesh_mix.sh ../shared/data/SMAL_r runs/augdata/smal_r_species_mix
# here without the remeshed copies (train_orig.txt), so it compares with
# configs/smal_r_wtfm_remesh_species.yaml on the same validation pairs.
# Shipped: checkpoints/smal_r_wtfm_species.safetensors = best.safetensors of this config (seed 1,
# 1 thread), step 1000, validation 5.134 (at fmap.k 50; 5.304 at 80, 5.565 at 128); test 4.259.
# Paths are relative to the repository root.
data:
  dir: runs/augdata/smal_r_species_mix   # made by tools/make_remesh_mix.sh (VAL=..., above)
  train_list: train_orig.txt   # originals only, then the validation shapes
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
  schedule: constant
train:
  steps: 3000
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/smal_r_wtfm_species
  augment: false
eval:
  every: 250
  zoomout: ""
