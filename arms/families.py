"""Structure families: declarative descriptions of arms, and the blueprints built from them.

A `Family` names a spine of `n_links` serial links (base keypoint j0 ... tip keypoint jn) and the
features laid on it: parallelogram loops on links, side links at joints, triangulated (truss)
links. Its sub-structures are the end-effector variants in `END_EFFECTORS`. `blueprint()` turns
a family, a sub-structure and drawn dimensions into a `Blueprint`: bodies, joints, sites
(keypoints) and the keypoint graph, in the arm's own frame with every hinge at zero (the arm
then lies in its x-y plane).

Planar families hinge every joint about z. Spatial families (`joints`) turn each spine joint
about its own axis code in `JOINT_AXES`: z (yaw in the arm's plane), y (pitch out of it), x
(roll about the link) or a ball (three hinges z, y, x through one point, which turn the link
like a ball joint away from gimbal lock while the tracker keeps angles as its variables);
their side links and fingers hinge about y, out of the plane.

Adding a family is one `register(Family(...))` call, or one entry under `extra_families` in a
dataset config (see `family_from_config`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

#: end-effector variants: extra keypoints at the tip (see `_end_effector`).
END_EFFECTORS = ("tip", "fork", "triangle", "tbar")
#: kinds of link, in the order of their codes in the `link_type` array of a dataset file.
LINK_TYPES = ("arm", "loop", "branch", "truss", "end_effector")
#: extra keypoints each end effector adds.
EE_KEYPOINTS = {"tip": 0, "fork": 2, "triangle": 2, "tbar": 3}
#: hinge axes (in the body's frame) of each joint code; a ball is three hinges in one point
JOINT_AXES: dict[str, tuple[tuple[float, float, float], ...]] = {
    "z": ((0.0, 0.0, 1.0),),
    "y": ((0.0, 1.0, 0.0),),
    "x": ((1.0, 0.0, 0.0),),
    "ball": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),
}


@dataclass(frozen=True)
class Family:
    """A structure family: the spine and its features; sub-structures are end effectors.

    parallelograms: links (1-based) closed into a parallelogram four-bar by a `connect` equality.
    branches: (joint, count) pairs: `count` hinged side links at spine joint j<joint>.
    trusses: links (1-based) triangulated by an apex keypoint (a rigid triangle when fixed).
    joints: a `JOINT_AXES` code per spine joint h1..hn (a spatial arm); () = all z (planar).
    A parallelogram's link needs a one-axis joint (its bar and coupler hinge about that axis).
    """

    name: str
    n_links: int
    parallelograms: tuple[int, ...] = ()
    branches: tuple[tuple[int, int], ...] = ()
    trusses: tuple[int, ...] = ()
    end_effectors: tuple[str, ...] = END_EFFECTORS
    joints: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.n_links < 1:
            raise ValueError(f"family {self.name}: n_links must be >= 1, got {self.n_links}")
        for i in (*self.parallelograms, *self.trusses):
            if not 1 <= i <= self.n_links:
                raise ValueError(f"family {self.name}: link {i} is not in 1..{self.n_links}")
        for j, c in self.branches:
            if not 1 <= j <= self.n_links - 1 or c < 1:
                raise ValueError(f"family {self.name}: branch ({j}, {c}) needs 1 <= joint < n")
        for e in self.end_effectors:
            if e not in END_EFFECTORS:
                raise ValueError(f"family {self.name}: unknown end effector '{e}'")
        if self.joints and len(self.joints) != self.n_links:
            raise ValueError(f"family {self.name}: joints needs {self.n_links} codes")
        for code in self.joints:
            if code not in JOINT_AXES:
                raise ValueError(
                    f"family {self.name}: joint '{code}' is not one of {list(JOINT_AXES)}"
                )
        for i in self.parallelograms:
            if len(JOINT_AXES[self.joint(i)]) != 1:
                raise ValueError(
                    f"family {self.name}: parallelogram link {i} needs a hinge, not a ball"
                )

    @property
    def spatial(self) -> bool:
        """True when some joint turns out of the x-y plane (keypoints are then 3-D)."""
        return any(code != "z" for code in self.joints)

    def joint(self, k: int) -> str:
        """The joint code of spine joint h<k> (1-based)."""
        return self.joints[k - 1] if self.joints else "z"

    def n_keypoints(self, ee: str) -> int:
        return (
            self.n_links
            + 1
            + 2 * len(self.parallelograms)
            + sum(c for _, c in self.branches)
            + len(self.trusses)
            + EE_KEYPOINTS[ee]
        )


REGISTRY: dict[str, Family] = {}


def register(family: Family) -> Family:
    """Add `family` to the registry (a new family is one call of this)."""
    REGISTRY[family.name] = family
    return family


# The eight families of the datasets: seven on 3- and 4-link arms, one on 5-link arms.
register(Family("chain3", 3))
register(Family("chain4", 4))
register(Family("parallel3", 3, parallelograms=(2,)))
register(Family("parallel4", 4, parallelograms=(3,)))
register(Family("branch3", 3, branches=((1, 1),)))
register(Family("branch4", 4, branches=((2, 2),)))
register(Family("truss4", 4, trusses=(1, 3)))
register(Family("parallel5", 5, parallelograms=(2,)))
# More 5-link families, and long chains for scaling studies (6 to 12 links).
register(Family("chain5", 5))
register(Family("branch5", 5, branches=((2, 1), (4, 1))))
register(Family("truss5", 5, trusses=(2, 4)))
for _n in range(6, 13):
    register(Family(f"chain{_n}", _n))
# Spatial arms: the eight families' graphs with joints about different axes and ball joints
# (conf/dataset/spatial_fixed.yaml, spatial_dynamic.yaml).
register(Family("spatial_chain3", 3, joints=("ball", "y", "z")))
register(Family("spatial_chain4", 4, joints=("z", "y", "x", "y")))
register(Family("spatial_parallel3", 3, parallelograms=(2,), joints=("ball", "y", "z")))
register(Family("spatial_parallel4", 4, parallelograms=(3,), joints=("z", "y", "y", "ball")))
register(Family("spatial_branch3", 3, branches=((1, 1),), joints=("ball", "z", "y")))
register(Family("spatial_branch4", 4, branches=((2, 2),), joints=("z", "y", "ball", "y")))
register(Family("spatial_truss4", 4, trusses=(1, 3), joints=("ball", "y", "z", "y")))
register(Family("spatial_parallel5", 5, parallelograms=(2,), joints=("z", "y", "x", "ball", "y")))


def family_from_config(name: str, entry: dict) -> Family:
    """A family from a config entry such as `{n_links: 6, parallelograms: [2], branches: [[3, 1]]}`."""
    return Family(
        name=name,
        n_links=int(entry["n_links"]),
        parallelograms=tuple(int(i) for i in entry.get("parallelograms", ())),
        branches=tuple((int(j), int(c)) for j, c in entry.get("branches", ())),
        trusses=tuple(int(i) for i in entry.get("trusses", ())),
        end_effectors=tuple(entry.get("end_effectors", END_EFFECTORS)),
        joints=tuple(str(j) for j in entry.get("joints", ())),
    )


def get_family(name: str) -> Family:
    if name not in REGISTRY:
        raise KeyError(f"unknown structure family '{name}'; `python -m arms list` shows them")
    return REGISTRY[name]


# --------------------------------------------------------------------------------------------
# Blueprints


@dataclass
class BodySpec:
    """One rigid body, placed in its parent's frame; joints act at its origin.

    hinge: name of its hinge (or None), about `axes[0]`; more axes are more hinges in the same
    point, named `hinge_1`, `hinge_2` (a ball); slide: name of the slide variable that moves its
    origin along its own x axis (used only for dynamic-length arms).
    """

    name: str
    parent: str | None  # None: the arm's root, attached to the scene
    pos: tuple[float, float]
    angle: float = 0.0
    hinge: str | None = None
    slide: str | None = None
    sites: dict[str, tuple[float, float]] = field(default_factory=dict)
    segments: list[tuple[tuple[float, float], tuple[float, float]]] = field(default_factory=list)
    axes: tuple[tuple[float, float, float], ...] = JOINT_AXES["z"]

    @property
    def hinges(self) -> list[tuple[str, tuple[float, float, float]]]:
        """(name, axis) of each hinge of the body, in MuJoCo's order of application."""
        if not self.hinge:
            return []
        return [(self.hinge if k == 0 else f"{self.hinge}_{k}", a) for k, a in enumerate(self.axes)]


@dataclass
class Blueprint:
    """A planar arm: bodies in tree order, keypoints (site names) and the keypoint graph.

    couplings: hinge -> {independent hinge: coefficient}; a coupled hinge follows a linear
    combination of independent ones (this is what holds a parallelogram closed exactly).
    loops: pairs of sites held together by `connect` equality constraints.
    spine: indices into `edges` of the n_links arm links, base to tip.
    edge_types: code (index into LINK_TYPES) of each edge.
    """

    family: str
    substructure: str
    n_links: int
    bodies: list[BodySpec]
    keypoints: list[str]
    edges: list[tuple[int, int]]
    spine: list[int]
    tip: str
    loops: list[tuple[str, str]]
    couplings: dict[str, dict[str, float]]
    slides: list[str]  # slide variables s1..sn, one per spine link
    reach: float  # sum of the spine link lengths
    edge_types: list[int] = field(default_factory=list)

    spatial: bool = False  # some hinge turns out of the x-y plane

    @cached_property
    def hinges(self) -> list[str]:
        return [name for b in self.bodies for name, _ in b.hinges]

    @cached_property
    def free_hinges(self) -> list[str]:
        """Independent hinge variables, the unknowns of IK."""
        return [h for h in self.hinges if h not in self.couplings]

    def adjacency(self) -> np.ndarray:
        k = len(self.keypoints)
        a = np.zeros((k, k), dtype=np.uint8)
        for i, j in self.edges:
            a[i, j] = a[j, i] = 1
        return a


@dataclass
class Dimensions:
    """Drawn sizes of one arm (metres, radians)."""

    lengths: np.ndarray  # [n_links] spine link lengths
    bracket: dict[int, tuple[float, float]]  # parallelogram link -> offset of the bar pivot
    side: dict[tuple[int, int], tuple[float, float]]  # (joint, m) -> (length, angle)
    apex: dict[int, tuple[float, float]]  # truss link -> apex (along, across) / link length
    ee_size: float
    ee_angle: float


def draw_dimensions(
    family: Family, rng: np.random.Generator, length_min: float, length_max: float
) -> Dimensions:
    """Random sizes for `family`; spine links uniform in [length_min, length_max]."""
    n = family.n_links
    lengths = rng.uniform(length_min, length_max, size=n)
    bracket = {}
    for i in family.parallelograms:
        side = 1.0 if rng.random() < 0.5 else -1.0
        bracket[i] = (-rng.uniform(0.0, 0.15), side * rng.uniform(0.4, 0.55))
    side_links = {}
    for j, c in family.branches:
        for m in range(c):
            sign = 1.0 if m % 2 == 0 else -1.0
            if c == 1 and rng.random() < 0.5:
                sign = -sign
            side_links[(j, m)] = (rng.uniform(0.45, 0.7), sign * rng.uniform(0.8, 1.5))
    apex = {}
    for i in family.trusses:
        side = 1.0 if rng.random() < 0.5 else -1.0
        apex[i] = (rng.uniform(0.35, 0.65), side * rng.uniform(0.25, 0.4))
    return Dimensions(
        lengths=lengths,
        bracket=bracket,
        side=side_links,
        apex=apex,
        ee_size=rng.uniform(0.4, 0.55),
        ee_angle=rng.uniform(0.4, 0.7),
    )


class _Draft:
    """A blueprint being drawn: its bodies, keypoints and edges, added stage by stage."""

    def __init__(self, family: Family, dims: Dimensions):
        self.family, self.dims = family, dims
        self.L = [float(x) for x in dims.lengths]
        self.bodies: list[BodySpec] = []
        self.keypoints: list[str] = []
        self.edges: list[tuple[int, int]] = []
        self.edge_types: list[int] = []
        self.couplings: dict[str, dict[str, float]] = {}
        self.loops: list[tuple[str, str]] = []
        self.spine: list[int] = []
        self.node = {0: "base"}  # the body at the end of each link
        self.kind = "arm"  # the kind of the edges being added
        self.index: dict[str, int] = {}

    def kp(self, name: str) -> int:
        self.index[name] = len(self.keypoints)
        self.keypoints.append(name)
        return self.index[name]

    def edge(self, a: str, b: str) -> int:
        self.edges.append((self.index[a], self.index[b]))
        self.edge_types.append(LINK_TYPES.index(self.kind))
        return len(self.edges) - 1

    def body(self, name: str) -> BodySpec:
        return next(b for b in self.bodies if b.name == name)

    def chain(self) -> None:
        """base -> l1 (hinge h1) -> n1 (slide s1) -> l2 ... -> nn: the spine j0 - j1 - ... - jn."""
        L, family = self.L, self.family
        self.bodies.append(BodySpec("base", None, (0.0, 0.0), sites={"j0": (0.0, 0.0)}))
        self.kp("j0")
        for k in range(1, family.n_links + 1):
            self.bodies.append(
                BodySpec(
                    f"l{k}",
                    self.node[k - 1],
                    (0.0, 0.0),
                    hinge=f"h{k}",
                    segments=[((0, 0), (L[k - 1], 0))],
                    axes=JOINT_AXES[family.joint(k)],
                )
            )
            self.bodies.append(
                BodySpec(
                    f"n{k}", f"l{k}", (L[k - 1], 0.0), slide=f"s{k}", sites={f"j{k}": (0.0, 0.0)}
                )
            )
            self.node[k] = f"n{k}"
            self.kp(f"j{k}")
            self.spine.append(self.edge(f"j{k - 1}", f"j{k}"))

    def parallelograms(self) -> None:
        # Bar pivot p on the node at j(i-1); the bar, as long as link i, ends at c, which a
        # coupler hinged at ji holds by a connect equality. Hinges coupled: bar = h_i,
        # coupler = -h_i, so the coupler stays parallel to the parent and the loop stays closed.
        self.kind = "loop"
        L = self.L
        for i in self.family.parallelograms:
            ux, uy = self.dims.bracket[i][0] * L[i - 1], self.dims.bracket[i][1] * L[i - 1]
            parent = self.node[i - 1]
            pb = self.body(parent)
            pb.sites[f"p{i}"] = (ux, uy)
            pb.segments.append(((0.0, 0.0), (ux, uy)))
            link_axes = JOINT_AXES[self.family.joint(i)]  # bar and coupler turn with link i
            self.bodies.append(
                BodySpec(
                    f"bar{i}",
                    parent,
                    (ux, uy),
                    hinge=f"hb{i}",
                    segments=[((0, 0), (L[i - 1], 0))],
                    axes=link_axes,
                )
            )
            self.bodies.append(
                BodySpec(
                    f"barn{i}", f"bar{i}", (L[i - 1], 0.0), slide=f"s{i}", sites={f"c{i}": (0, 0)}
                )
            )
            self.bodies.append(
                BodySpec(
                    f"cpl{i}",
                    self.node[i],
                    (0.0, 0.0),
                    hinge=f"hc{i}",
                    sites={f"cc{i}": (ux, uy)},
                    segments=[((0.0, 0.0), (ux, uy))],
                    axes=link_axes,
                )
            )
            self.couplings[f"hb{i}"] = {f"h{i}": 1.0}
            self.couplings[f"hc{i}"] = {f"h{i}": -1.0}
            self.loops.append((f"c{i}", f"cc{i}"))
            self.kp(f"p{i}")
            self.kp(f"c{i}")
            self.edge(f"j{i - 1}", f"p{i}")
            self.edge(f"p{i}", f"c{i}")
            self.edge(f"j{i}", f"c{i}")

    @property
    def side_axes(self):
        return JOINT_AXES["y" if self.family.spatial else "z"]  # side links and fingers

    def branches(self) -> None:
        self.kind = "branch"
        for j, c in self.family.branches:
            for m in range(c):
                length, angle = self.dims.side[(j, m)]
                ls = length * self.L[j - 1]
                name = f"b{j}_{m}"
                self.bodies.append(
                    BodySpec(
                        f"side{j}_{m}",
                        self.node[j],
                        (0.0, 0.0),
                        angle=angle,
                        hinge=f"hs{j}_{m}",
                        sites={name: (ls, 0.0)},
                        segments=[((0, 0), (ls, 0))],
                        axes=self.side_axes,
                    )
                )
                self.kp(name)
                self.edge(f"j{j}", name)

    def trusses(self) -> None:
        self.kind = "truss"
        for i in self.family.trusses:
            along, across = self.dims.apex[i]
            lb = self.body(f"l{i}")
            pos = (along * self.L[i - 1], across * self.L[i - 1])
            lb.sites[f"a{i}"] = pos
            lb.segments += [((0.0, 0.0), pos), (pos, (self.L[i - 1], 0.0))]
            self.kp(f"a{i}")
            self.edge(f"j{i - 1}", f"a{i}")
            self.edge(f"a{i}", f"j{i}")

    def end_effector(self, ee: str) -> None:
        self.kind = "end_effector"
        n, dims = self.family.n_links, self.dims
        _end_effector(
            self.bodies, self.node[n], f"j{n}", ee, dims.ee_size * self.L[n - 1], dims.ee_angle,
            self.kp, self.edge, self.side_axes,
        )  # fmt: skip


def blueprint(family: Family, ee: str, dims: Dimensions) -> Blueprint:
    """The arm of `family` with end effector `ee` and sizes `dims`, all hinges at zero.

    Body tree: base -> l1 (hinge h1) -> n1 (slide s1) -> l2 (hinge h2) -> n2 ... -> ln -> nn.
    Link k runs from keypoint j(k-1) (origin of l<k>) to jk (origin of node n<k>); then the
    parallelogram loops, side branches, trusses and the end effector, each edge of its kind.
    """
    if ee not in family.end_effectors:
        raise KeyError(f"family {family.name} has no sub-structure '{ee}'")
    n = family.n_links
    d = _Draft(family, dims)
    d.chain()
    d.parallelograms()
    d.branches()
    d.trusses()
    d.end_effector(ee)
    return Blueprint(
        family=family.name,
        substructure=ee,
        n_links=n,
        bodies=d.bodies,
        keypoints=d.keypoints,
        edges=d.edges,
        spine=d.spine,
        tip=f"j{n}",
        loops=d.loops,
        couplings=d.couplings,
        slides=[f"s{k}" for k in range(1, n + 1)],
        reach=float(sum(d.L)),
        edge_types=d.edge_types,
        spatial=family.spatial,
    )


def _end_effector(bodies, tip_body, tip, ee, size, angle, kp, edge, axes) -> None:
    tb = next(b for b in bodies if b.name == tip_body)
    if ee == "tip":
        return
    if ee == "fork":  # two hinged fingers: a gripper that opens and closes
        for m, sign in enumerate((1.0, -1.0)):
            name = f"f{m + 1}"
            bodies.append(
                BodySpec(
                    f"finger{m + 1}",
                    tip_body,
                    (0.0, 0.0),
                    angle=sign * angle,
                    hinge=f"hf{m + 1}",
                    sites={name: (size, 0.0)},
                    segments=[((0, 0), (size, 0))],
                    axes=axes,
                )
            )
            kp(name)
            edge(tip, name)
    elif ee == "triangle":  # a closed rigid triangle
        for m, sign in enumerate((1.0, -1.0)):
            p = (size * math.cos(angle), sign * size * math.sin(angle))
            tb.sites[f"e{m + 1}"] = p
            tb.segments.append(((0.0, 0.0), p))
            kp(f"e{m + 1}")
            edge(tip, f"e{m + 1}")
        tb.segments.append((tb.sites["e1"], tb.sites["e2"]))
        edge("e1", "e2")
    elif ee == "tbar":  # a stem and a cross bar
        w = 0.8 * size
        tb.sites.update({"tc": (size, 0.0), "tl": (size, w), "tr": (size, -w)})
        tb.segments += [((0.0, 0.0), (size, 0.0)), ((size, w), (size, -w))]
        for name in ("tc", "tl", "tr"):
            kp(name)
        edge(tip, "tc")
        edge("tc", "tl")
        edge("tc", "tr")
