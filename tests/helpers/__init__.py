"""Helpers shared by the tests, imported by name (`from helpers.configs import compose_train`):
`arms` (generator configs and small files), `cli` (the console script in-process), `configs` (the composed train config and tiny
networks), `packaged` (tiny packaged model files), `runs` (fake run directories). Keypoint
arrays with known links come from `structure_learning.data.synthetic` (benches use them too)."""
