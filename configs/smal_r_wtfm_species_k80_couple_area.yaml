# SMAL_r, unsupervised: the FAUST_r lineage's last two changes applied to the animals, fine-tuned from
# checkpoints/smal_r_wtfm_species_k80.safetensors (WTFM + Sinkhorn, k = 80, the species split):
# the coupling of the functional maps and the features' soft point maps (loss.w_couple 1, ULRSSM's
# coupling, Cao et al. 2023) and the Sinkhorn term's samples drawn by vertex area, Adam 2.5e-4
# cosine over 1500 steps, validated as that model is shipped (eval.fmap_mu 3e-2, eval.fmap_symmetric).
# Validation every 250 steps: 5.279, 5.441, 5.441 (the model it starts from: 4.584): stopped at
# step 750, not shipped; configs/smal_r_wtfm_species_k80_area.yaml takes the coupling out.
# Data: as configs/smal_r_wtfm_species_k80.yaml. Paths are relative to the repository root.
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
  w_couple: 1.0        # the coupling term (tau and couple_samples: their defaults, 0.07 and 1000)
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
  steps: 1500
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/smal_r_wtfm_species_k80_couple_area
  init: checkpoints/smal_r_wtfm_species_k80.safetensors
  augment: false
eval:
  every: 250
  zoomout: ""
  fmap_mu: 3.0e-2
  fmap_symmetric: true
