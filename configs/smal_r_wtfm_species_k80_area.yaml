# SMAL_r, unsupervised: configs/smal_r_wtfm_species_k80_couple_area.yaml without the coupling term
# (the Sinkhorn term's samples by area only), over 750 steps (the k = 80 model it starts from was
# best at step 750 of its run): which of the two changes costs the animals.
# Validation every 250 steps: 4.835, 5.081, 5.086 (start 4.584): this one costs too; any further
# training on the 26 training animals loses on the validation species (overfitting, as the
# remeshing run did after step 1500: README "Results on SMAL_r"). Not shipped.
data:
  dir: runs/augdata/smal_r_species_mix   # tools/make_remesh_mix.sh, as in configs/smal_r_wtfm_species.yaml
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
  k: 80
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
  sinkhorn_sampling: area
optim:
  type: adam
  lr: 2.5e-4
  schedule: cosine
train:
  steps: 750
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/smal_r_wtfm_species_k80_area
  init: checkpoints/smal_r_wtfm_species_k80.safetensors
  augment: false
eval:
  every: 250
  zoomout: ""
  fmap_mu: 3.0e-2
  fmap_symmetric: true
