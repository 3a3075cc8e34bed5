"""Diagnostics still in use: where a run's false links lie (`errors`), whether the sparse
inference path changes an answer (`sparse_check`), how the view search and its routing cue
split a file's scenes (`view_objective`). Run as `python -m bench.diagnostics.NAME --help`."""
