# The 'spatial_fixed' setting: one spatial arm per episode (fixed link lengths), joints about
# different axes and ball joints (arms/families.py), x-y-z keypoints; with camera=tilted the
# keypoints are one camera's image of the 3-D motion and keypoints_world the x-y-z.
name: spatial_fixed
kinematics: fixed  # fixed | dynamic (slide joints; each link +-10 % or more, total length constant)
n_objects: 1  # arms per scene
# the eight families' graphs as spatial arms (see `python -m arms list`)
families: [spatial_chain3, spatial_chain4, spatial_parallel3, spatial_parallel4, spatial_branch3,
  spatial_branch4, spatial_truss4, spatial_parallel5]
extra_families: {}
unseen_test_links: [5]  # split 'unseen' tests on arms of these link counts, trains on the rest
seen_test_per_structure: 15  # split 'seen': test episodes per family
val_fraction: 0.1  # validation share carved from train (per family)
