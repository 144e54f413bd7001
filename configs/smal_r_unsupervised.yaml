# SMAL_r (animals of several species: cats, dogs, foxes, wolves, lions, horses, cows, hippos),
# unsupervised: no ground truth is used in training. The recipe of configs/faust_r_unsupervised.yaml
# (SURFMNet bijectivity + orthogonality, light Laplacian commutativity, FM/soft-map coupling, the
# orientation term with fixed WKS operators, WKS input), on non-isometric pairs.
# Train: SMAL_r train.txt minus its last 6 shapes (26 shapes, 650 ordered pairs); validation: those
# 6 (15 pairs); test: the 136 pairs i < j of the 17 test shapes.
# Paths are relative to the directory dfm runs in (the repository root).
data:
  dir: ../shared/data/SMAL_r
  train_list: train.txt
  test_list: test.txt
  val_last: 6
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
  k: 30
  mu: 1.0e-3
  mask: laplacian
  both_directions: true
loss:
  type: unsupervised
  w_bij: 1.0
  w_orth: 1.0
  w_lap: 1.0e-3
  w_pre: 0
  w_couple: 1.0
  tau: 0.07
  couple_samples: 1000
  w_orient: 0.1
  orient_wks: strided  # the descriptors as this model was trained: rows of model.k_eig entries read
                       # with a stride of fmap.k (the default first_k reads the first fmap.k eigenpairs)
optim:
  type: adam
  lr: 1.0e-3
  schedule: cosine
  min_lr: 1.0e-5
train:
  steps: 1500         # 2.3 epochs of the 650 ordered pairs
  checkpoint_every: 250
  seed: 1
  threads: 2
  log_every: 50
  out_dir: runs/smal_r_unsupervised
  augment: false
eval:
  every: 250
  zoomout: ""
