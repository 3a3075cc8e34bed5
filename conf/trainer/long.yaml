# The default profile with 100 epochs instead of 60 (2026-12-18): at 60 epochs the validation
# F1 of lstm_freq_jerk and lstm_context still rose in their last epochs (best epochs 56-59).
# The recipe of the four LSTM models in Table 5.2: at 10 seeds it adds 0.6 to 2.6 points of
# test F1 on unseen topologies (docs/results.md, "Table 5.2 with `trainer=long`"); the
# transformer gains nothing from it there. Since 2026-12-21 (session 13) also the profile of the
# four Table 5.1 cells short of the thesis (`lstm_freq_jerk` dynamic, `lstm_context`, the
# transformer dynamic), which it moves closer (docs/results.md, "Table 5.1 at 100 epochs"). About 1.7 times the default's time: 2 to 8.5 minutes a
# run here, two side by side. Early stopping keeps its patience of 60 epochs
# (callbacks/default.yaml), so a run trains at least the default's 60.
defaults:
  - default

max_epochs: 100
