"""The default model's tables in docs/results.md are generated from the bench outputs."""

from __future__ import annotations

from structure_learning.reporting import default_model_tables as T


def test_the_docs_tables_are_the_bench_outputs():
    """Fails when a table differs from what docs/results/default_model/ gives, or the listing
    in docs/models.md from what `structure-learning models` prints: run
    `python -m structure_learning.reporting.default_model_tables --write`."""
    assert T.main(["--check"]) == 0
    text = T.DOC.read_text()
    for name in [*T.TABLES, "default-model-tilts"]:
        assert f"<!-- generated:{name} -->" in text, name
    assert "<!-- generated:models-listing -->" in T.MODELS_DOC.read_text()


def test_cells_read_each_bench_format_and_a_missing_output_is_a_dash(tmp_path):
    (tmp_path / "files_shipped.txt").write_text(
        "model relational (x.pt)\n"
        "file                         split    noise     n      F1  false missed  ms/scene\n"
        "fixed.h5                     unseen   0.000   125  0.9992      2      0       6.8\n"
        "fixed.h5                     unseen   0.010   125  0.9960      2      0       6.9\n"
        "f1_min=0.9960\n"
    )
    (tmp_path / "views_shipped.txt").write_text(
        " noise  persp  tilt  rectify    plane\n"
        " 0.000   0.00     0   0.9983   0.9983\n"
        " 0.000   0.30    60   0.9901   0.7640\n"
        "time_ratio=1.47\n"
    )
    (tmp_path / "structureless_shipped.txt").write_text(
        "cand.random_walks_2d.false_links=1.5\ncand.random_walks_3d.false_links=0.0\n"
        "rigidity.random_walks_2d.false_links=0.0\nrigidity.random_walks_3d.false_links=0.0\n"
    )
    (tmp_path / "mocap_shipped.txt").write_text(
        "f1_front=0.8\nf1_front_rigid_excluded=0.9\nf1_front_noisy=0.7\n"
        "f1_front_noisy_rigid_excluded=0.75\n"
    )
    (tmp_path / "mocap_variants_shipped.txt").write_text(
        "== python -m bench.mocap walk.bvh --frames 100\nf1_side=0.6\nf1_side_noisy=0.5\n"
        "== python -m bench.mocap walk.bvh --fps 60\nf1_side=0.9\nf1_side_noisy=0.8\n"
    )
    out = T.Outputs(tmp_path)
    assert T.variant_cell("--fps 60", "side")(out, "shipped") == "0.900 / 0.800"
    assert T.variant_cell("--frames 400", "side")(out, "shipped") is None
    assert T.files_cell("files", "fixed.h5", (0.0, 0.01))(out, "shipped") == "0.9992 / 0.9960"
    assert T.files_cell("files", "fixed.h5", (0.0, 0.03))(out, "shipped") is None
    assert T.views_cell("views", (0.0,))(out, "shipped") == "0.9901"
    assert T.structureless_cell("random_walks")(out, "shipped") == "1.5 / 0"
    assert T.mocap_cell("front")(out, "shipped") == "0.800 / 0.700 (0.900 / 0.750)"
    assert T.mocap_cell("front", "mocap_people")(out, "shipped") is None
    (tmp_path / "mocap_people_shipped.txt").write_text("f1_side=0.91\nf1_side_noisy=0.9\n")
    assert T.mocap_cell("side", "mocap_people")(T.Outputs(tmp_path), "shipped") == "0.910 / 0.900"
    (tmp_path / "tilts_dynamic_shipped.txt").write_text(
        " noise  persp  tilt  rectify    plane\n"
        " 0.000   0.00     0   0.9990   0.9983\n"
        " 0.010   0.30    60   0.9804   0.7431\n"
        " 0.030   0.30    60   0.9494   0.7431\n"
        " 0.030   0.00    30   0.9600   0.8000\n"
        "f1_rectify_min=0.9494\nf1_plane_min=0.7431\ntime_ratio=1.55\n"
    )
    rows = T.tilts_md(out)
    assert (
        rows[3]
        == "| `dynamic.h5` (planar, sliding links) | 0.9494 | 0.7431 | 1.55 | 0.9990 / 0.9804 / 0.9494 |"
    )
    assert rows[2].endswith("| - | - | - | - |")
    lines = T.table_md("x", [("fixed", T.files_cell("files", "fixed.h5", (0.0,)))], out)
    assert lines[-1] == "| fixed |" + " - |" * (len(T.COLUMNS) - 1) + " 0.9992 |"
    assert T.main([str(tmp_path / "nowhere"), "--check"]) == 2
