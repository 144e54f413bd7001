# FAUST_r, unsupervised: configs/faust_r_wtfm_remesh_k80_twosubj_couple3000.yaml with the
# Sinkhorn term's vertex samples drawn by area (loss.sinkhorn_sampling: area) instead of
# uniformly over the vertices: the only difference, so the two compare the sampling.
# Validation every 250 steps: 2.642, 2.632, 2.595, 2.576, 2.549, 2.517, 2.508, 2.494, 2.485,
# 2.486, 2.482, 2.481 @3000 (with vertex sampling: 2.678, 2.656, 2.619, 2.596, 2.574, 2.559,
# 2.539, 2.547, 2.521, 2.523, 2.515, 2.517); one person 2.189, two people 2.744; original meshes
# 2.219, anisotropic 2.740, mixed 2.482 (vertex: 2.188 / 2.785 / 2.541). Test (reported, not
# shipped: an ablation): 1.924, aniso 2.620, decimate 2.154, noise 2.080 (vertex: 1.896, 2.628,
# 2.134, 2.067). 35 min on one core beside a second run, seed 1, 1 thread.
# Data: as configs/faust_r_wtfm_remesh_k80_twosubj.yaml. Paths are relative to the repository root.
data:
  dir: runs/augdata/faust_r_remesh_mix2   # tools/make_remesh_mix.sh, as in configs/faust_r_wtfm_remesh_k80_twosubj.yaml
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
  lr: 5.0e-4
  schedule: cosine     # to 0 at the last step (the constant-lr run collapsed at its end)
train:
  steps: 3000
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_wtfm_remesh_k80_twosubj_couple3000_area
  init: checkpoints/faust_r_wtfm_remesh_k80_twosubj.safetensors   # the network fine-tuned
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
