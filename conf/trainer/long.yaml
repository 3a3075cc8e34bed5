# The default profile with 100 epochs instead of 60 (2026-12-18): at 60 epochs the validation
# F1 of lstm_freq_jerk and lstm_context still rose in their last epochs (best epochs 56-59), and
# 100 epochs added 2.7 to 3.5 points of test F1 at seed 0 (docs/results.md, "The budget, again").
# About 1.7 times the default's time: 3 to 5 minutes a run here, two side by side (more when
# other jobs share the cores). Early stopping keeps its
# patience of 60 epochs (callbacks/default.yaml), so a run trains at least the default's 60.
defaults:
  - default

max_epochs: 100
