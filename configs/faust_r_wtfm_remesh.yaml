# FAUST_r, unsupervised WTFM (configs/faust_r_wtfm.yaml) with remeshing augmentation: the
# training shapes tr_reg_000-069 in three triangulations each (FAUST_r's own, anisotropically
# remeshed, decimated to 2-3k vertices; 210 shapes, random pairs across versions), made by
#   DFM_DATA=../shared/data bash tools/make_remesh_mix.sh      (dfm perturb, seed 11)
# Chosen on validation pairs among tr_reg_070-079 in their original and anisotropic versions
# (190 pairs: a model is chosen for the triangulations it was not trained on as well as for
# the clean ones). The test sets (clean and the seed-1 perturbed sets of tools/robustness.sh)
# use other shapes and other draws.
# Two changes from faust_r_wtfm.yaml: the data, and a cosine schedule over 4000 steps.
# Shipped: checkpoints/faust_r_wtfm_remesh.safetensors = best.safetensors of this config with
# --set train.threads=1 (seed 1): step 1000, validation 2.572 (original pairs 2.253, anisotropic
# 2.845, mixed 2.593; faust_r_wtfm.safetensors on the same pairs: 4.237 = 2.111 / 4.589 / 5.034).
# Test (190 pairs): clean 2.324, aniso 2.876, decimate 2.513, noise 2.393 (README "Robustness").
# Validation after step 1000: 2.59-2.65 to step 2500, then 2.71-2.83 (the later steps fit the
# training triangulations; the cosine schedule did not prevent it).
# Paths are relative to the directory dfm runs in (the repository root).
data:
  dir: runs/augdata/faust_r_remesh_mix   # made by tools/make_remesh_mix.sh
  train_list: train.txt
  test_list: test.txt
  val_list: val.txt    # tr_reg_070-079, original and anisotropic (190 pairs), never trained on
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
  k: 50                # the paper's 50 eigenpairs (its Table 6)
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
  out_dir: runs/faust_r_wtfm_remesh
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
