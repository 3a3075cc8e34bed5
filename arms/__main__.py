"""Command line of the generator.

    python -m arms dataset=fixed episodes_per_structure=5 out=PATH.h5   # generate (Hydra app)
    python -m arms list                                                   # families
    python -m arms merge SHARD.h5... out=PATH.h5 [overwrite=true]         # combine shards
    python -m arms combine FILE.h5... out=PATH.h5 [overwrite=true] [lift=true]  # files as one
    python -m arms render PATH.h5 --episode I --out FILE.png|gif|mp4      # look at an episode

Bad input gives one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys

from arms import shared_dir

CONF_DIR = shared_dir("conf")


def _fail(message: str) -> None:
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)


def list_families() -> list[str]:
    """Lines `family/substructure n_links n_keypoints`, the families of the datasets first."""
    from arms.families import REGISTRY

    return [
        f"{f.name}/{ee} {f.n_links} {f.n_keypoints(ee)}"
        for f in REGISTRY.values()
        for ee in f.end_effectors
    ]


def _files_out(args: list[str]) -> tuple[list[str], dict[str, str], set[str]]:
    """`FILE... out=PATH [overwrite=true]` -> (files, options, unknown option names)."""
    files = [a for a in args if "=" not in a]
    opts = dict(a.split("=", 1) for a in args if "=" in a)
    return files, opts, set(opts) - {"out", "overwrite"}


def _write_files(fn, files: list[str], opts: dict[str, str], **kwargs):
    """fn(files, out, overwrite=..., **kwargs) with a UserError as one line and exit code 2."""
    from arms.dataset import UserError

    try:
        overwrite = opts.get("overwrite", "false").lower() == "true"
        return fn(files, opts["out"], overwrite=overwrite, **kwargs)
    except UserError as err:
        _fail(str(err))


def _merge(args: list[str]) -> None:
    from arms.dataset import merge

    shards, opts, unknown = _files_out(args)
    if unknown:
        _fail(f"merge takes SHARDS... out=PATH.h5 [overwrite=true]; unknown: {', '.join(unknown)}")
    if not shards or "out" not in opts:
        _fail("usage: python -m arms merge SHARD.h5 [SHARD.h5 ...] out=PATH.h5")
    print(_write_files(merge, shards, opts))


def _combine(args: list[str]) -> None:
    from arms.dataset import combine

    files, opts, unknown = _files_out(args)
    usage = "python -m arms combine FILE.h5 FILE.h5 [...] out=PATH.h5 [overwrite=true] [lift=true]"
    if unknown - {"lift"} or len(files) < 2 or "out" not in opts:
        _fail(f"usage: {usage}")
    lift = opts.get("lift", "false").lower() == "true"
    print(f"wrote {_write_files(combine, files, opts, lift=lift)}")


def _render(args: list[str]) -> None:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m arms render")
    ap.add_argument("path")
    ap.add_argument("--episode", type=int, default=0)
    ap.add_argument("--out", required=True, help="FILE.png (4 frames), .gif or .mp4")
    ap.add_argument("--frames", type=int, default=4, help="frames in a .png")
    ap.add_argument("--size", type=int, default=480)
    ap.add_argument("--backend", choices=("auto", "mujoco", "matplotlib"), default="auto")
    try:
        ns = ap.parse_args(args)
    except SystemExit as err:
        sys.exit(2 if err.code else 0)
    from arms.render import RenderError, render_episode

    try:
        out, backend = render_episode(
            ns.path, ns.episode, ns.out, frames=ns.frames, size=ns.size, backend=ns.backend
        )
    except RenderError as err:
        _fail(str(err))
    print(f"{out} ({backend})")


def _precheck(overrides: list[str]) -> None:
    """Compose the config as Hydra will and validate it, so bad input fails in one line."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from arms.dataset import UserError, check_output, output_path, validate

    names = sorted(p.stem for p in (CONF_DIR / "dataset").glob("*.yaml"))
    for o in overrides:
        if o.startswith("dataset=") and o.split("=", 1)[1] not in names:
            _fail(f"unknown dataset '{o.split('=', 1)[1]}'; choose one of: {', '.join(names)}")
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(config_name="arms", overrides=overrides)
    except (HydraException, OmegaConfBaseException, ValueError) as err:
        _fail(str(err).strip().splitlines()[0])
    try:
        validate(cfg)
        check_output(output_path(cfg), bool(cfg.overwrite))
    except UserError as err:
        _fail(str(err))
    except (TypeError, ValueError) as err:
        _fail(f"bad value: {err}")


def _hydra_app() -> None:
    import hydra
    from omegaconf import DictConfig, OmegaConf

    from arms import help_groups
    from arms.dataset import UserError, generate_dataset

    OmegaConf.register_new_resolver("help_groups", help_groups, replace=True)

    @hydra.main(config_path=str(CONF_DIR), config_name="arms", version_base="1.3")
    def app(cfg: DictConfig) -> None:
        try:
            path = generate_dataset(cfg)
        except UserError as err:
            _fail(str(err))
        print(path)

    app()


def main() -> None:
    args = sys.argv[1:]
    if args and args[0] == "list":
        try:
            print("\n".join(list_families()))
        except BrokenPipeError:  # `python -m arms list | head`
            sys.stderr.close()
        return
    if args and args[0] == "merge":
        _merge(args[1:])
        return
    if args and args[0] == "combine":
        _combine(args[1:])
        return
    if args and args[0] == "render":
        _render(args[1:])
        return
    flags = [a for a in args if a.startswith("-")]
    if not flags:  # a plain run (no --multirun, --help, --cfg): check the input first
        _precheck([a for a in args if not a.startswith("hydra")])
    _hydra_app()


if __name__ == "__main__":
    main()
