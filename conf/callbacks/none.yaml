# no callbacks (no checkpoints, no early stopping)
