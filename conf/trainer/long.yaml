# The default profile with 100 epochs instead of 60: the LSTM models' validation F1 still rises
# past epoch 60 (their best validation epochs in 100-epoch runs: 63-99), so their configs
# (conf/model/lstm_*.yaml) name this profile; the transformer's levels off by epoch 30 and keeps
# the default. About 1.7 times the default's time. Early stopping keeps its patience of 60
# epochs (callbacks/default.yaml), so a run trains at least the default's 60.
defaults:
  - default

max_epochs: 100
