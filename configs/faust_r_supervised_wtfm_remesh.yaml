# FAUST_r, supervised WTFM (configs/faust_r_supervised_wtfm.yaml) with remeshing augmentation: the
# training set of configs/faust_r_wtfm_remesh.yaml (tr_reg_000-069 in three triangulations each,
# tools/make_remesh_mix.sh), C_gt from the ground truth dfm perturb carried through. Chosen on the
# validation pairs among tr_reg_070-079, original and anisotropic (190 pairs).
# One change from faust_r_supervised_wtfm.yaml: the data (and 2500 steps instead of 3000, to fit
# the session; its cosine schedule ends at the last step either way).
# Shipped: checkpoints/faust_r_supervised_wtfm_remesh.safetensors = best.safetensors of this config
# with --set train.threads=1 (seed 1): step 2500, validation 2.347 (original pairs 2.102,
# anisotropic 2.629, mixed 2.331; faust_r_supervised_wtfm.safetensors on the same pairs 2.396 =
# 2.058 / 2.690 / 2.416). Test (190 pairs): clean 2.200 (tr_reg_092 2.11, which fails with
# faust_r_supervised_wtfm: 24.6), aniso 2.671, decimate 2.393, noise 2.247.
# Paths are relative to the directory dfm runs in (the repository root).
data:
  dir: runs/augdata/faust_r_remesh_mix   # made by tools/make_remesh_mix.sh
  train_list: train.txt
  test_list: test.txt
  val_list: val.txt    # tr_reg_070-079, original and anisotropic (190 pairs), never trained on
model:                 # DiffusionNet reference defaults
  width: 128
  n_blocks: 4
  mlp_hidden: 128
  dropout: 0.5
  out_features: 128
  k_eig: 128
  input: wks           # 128 energies, intrinsic (HKS 16 gave 2.684 after 1,600 steps, xyz with up-axis
  n_descr: 128         # rotations 2.784 after 3,000)
fmap:
  k: 50
  mu: 1.0e-3
  mask: laplacian
  both_directions: true
  layer: wtfm
  wtfm_scales: 5
  wtfm_solve: paper
loss:
  type: supervised
optim:
  type: adam
  lr: 1.0e-3
  schedule: cosine
  min_lr: 1.0e-5
train:
  steps: 2500
  checkpoint_every: 200
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_supervised_wtfm_remesh
  augment: true
eval:
  every: 250
  zoomout: ""           # ZoomOut is opt-in: dfm eval ... --zoomout 30:100 (about 10-20 s per pair here)
