# Long serial chains (6 to 12 links) for scaling studies; no 'unseen' split.
name: scaling
kinematics: fixed
n_objects: 1
families: [chain6, chain7, chain8, chain9, chain10, chain11, chain12]
extra_families: {}
unseen_test_links: []
seen_test_per_structure: 15
val_fraction: 0.1
