# Scenes of four independent arms, fixed link lengths: a size-generalisation test set for models
# trained on one- and two-arm data (up to 44 keypoints per scene).
name: multi4_fixed
kinematics: fixed  # fixed | dynamic (slide joints; each link +-10 % or more, total length constant)
n_objects: 4  # arms per scene
episodes_per_structure: 25  # the default of this setting (an evaluation set); override as usual
# families in the file, episodes_per_structure each (see `python -m arms list`)
families: [chain3, chain4, parallel3, parallel4, branch3, branch4, truss4, parallel5]
# new families as config entries, e.g. {myarm: {n_links: 6, parallelograms: [2], branches: [[3, 1]]}}
extra_families: {}
unseen_test_links: [5]  # split 'unseen' tests on arms of these link counts, trains on the rest
seen_test_per_structure: 15  # split 'seen': test episodes per family
val_fraction: 0.1  # validation share carved from train (per family)
