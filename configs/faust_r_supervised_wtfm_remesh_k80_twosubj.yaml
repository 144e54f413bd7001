# FAUST_r, supervised WTFM with remeshing augmentation and an 80 x 80 functional map
# (configs/faust_r_supervised_wtfm_remesh_k80.yaml) on the validation split with two people of
# configs/faust_r_wtfm_remesh_k80_twosubj.yaml: tr_reg_060-064 and tr_reg_075-079 held out,
# original and anisotropic (190 pairs, 100 of them between the two people); the other 70 shapes
# in three triangulations train. The data:
#   VAL="tr_reg_060 tr_reg_061 tr_reg_062 tr_reg_063 tr_reg_064 tr_reg_075 tr_reg_076 tr_reg_077 \
#     tr_reg_078 tr_reg_079" bash tools/make_remesh_mix.sh ../shared/data/FAUST_r \
#     runs/augdata/faust_r_remesh_mix2
# Shipped: checkpoints/faust_r_supervised_wtfm_remesh_k80_twosubj.safetensors = best.safetensors
# of this config (seed 1, 1 thread), step 2500, validation 2.300; test 1.704 (README "A validation
# split with two people"). Paths are relative to the repository root.
data:
  dir: runs/augdata/faust_r_remesh_mix2   # made by tools/make_remesh_mix.sh (VAL=..., above)
  train_list: train.txt
  test_list: test.txt
  val_list: val.txt    # tr_reg_060-064 and 075-079, original and anisotropic (190 pairs), never trained on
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
  out_dir: runs/faust_r_supervised_wtfm_remesh_k80_twosubj
  augment: true
eval:
  every: 250
  zoomout: ""           # ZoomOut is opt-in: dfm eval ... --zoomout 30:100 (about 10-20 s per pair here)
