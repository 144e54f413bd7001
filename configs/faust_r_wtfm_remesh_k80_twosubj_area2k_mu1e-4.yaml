# FAUST_r, unsupervised: a third fine-tuning round from
# checkpoints/faust_r_wtfm_remesh_k80_twosubj_couple5000_area2k.safetensors with the FM layer's
# regularisation lowered in training to the weight its point map is read with (fmap.mu 1e-4, the
# validation's choice of eval.fmap_mu for that model), validated as that model is used
# (eval.fmap_symmetric). Adam 2.5e-4 cosine over 1500 steps, area sampling, as the second round.
# Validation every 250 steps: 2.368, 2.367, 2.367, 2.364, 2.358 @1250, 2.359: worse than the model
# it starts from read at that weight (2.336) and than the same round at fmap.mu 1e-3
# (configs/faust_r_wtfm_remesh_k80_twosubj_area2k_again.yaml, 2.324). Not shipped.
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
  mu: 1.0e-4           # the weight the previous round's point map is read with (README "How the map is solved")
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
  lr: 2.5e-4
  schedule: cosine     # to 0 at the last step (the constant-lr run collapsed at its end)
train:
  steps: 1500
  checkpoint_every: 250
  seed: 1
  log_every: 50
  out_dir: runs/faust_r_wtfm_remesh_k80_twosubj_area2k_mu1e-4
  init: checkpoints/faust_r_wtfm_remesh_k80_twosubj_couple5000_area2k.safetensors   # the network fine-tuned
  augment: false       # WKS is rotation invariant
eval:
  every: 250
  zoomout: ""
  fmap_symmetric: true   # the point map from the mean of both directions' C (as the shipped models)
