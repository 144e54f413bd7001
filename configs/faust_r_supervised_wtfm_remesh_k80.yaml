# FAUST_r, supervised WTFM with remeshing augmentation (configs/faust_r_supervised_wtfm_remesh.yaml:
# the training shapes tr_reg_000-069 in three triangulations, made by tools/make_remesh_mix.sh;
# the loss ||C - C_gt||^2 with C_gt from the carried ground truth; cosine over 2500 steps) with an
# 80 x 80 functional map instead of 50 x 50: the point map of C_gt itself scores 1.52 at k = 50
# and 1.07 at k = 80 (bench/run fmap_floor), so at k = 50 the target of 2.0 left little room.
# Chosen on the 190 validation pairs of tr_reg_070-079, original and anisotropic (README
# "Results on FAUST_r"). Paths are relative to the repository root.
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
  k: 80                # as configs/faust_r_wtfm_k80.yaml (the floor of a k = 50 map: 1.52)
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
  out_dir: runs/faust_r_supervised_wtfm_remesh_k80
  augment: true
eval:
  every: 250
  zoomout: ""           # ZoomOut is opt-in: dfm eval ... --zoomout 30:100 (about 10-20 s per pair here)
