"""The robot model: a thin layer over Pinocchio that owns one model and one data.

All dynamics are Pinocchio's: ``M(q)`` from CRBA, ``C(q, q̇)`` from
``computeCoriolisMatrix`` (Christoffel form, so ``Ṁ − 2C`` is skew-symmetric, Property 3 of
the paper), ``g(q)`` from ``computeGeneralizedGravity`` and the frame kinematics from the joint
Jacobians and their time variation. Nothing here is global: every :class:`Robot` carries its
own ``pin.Model`` and ``pin.Data``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import (
    FloatingBaseError,
    MalformedURDFError,
    RobotModelError,
    UnknownFrameError,
    UnknownJointError,
    UnknownRobotError,
    URDFNotFoundError,
    format_choices,
)
from ..resources import data_dir, data_names
from .examples import example_names, find_example
from .joints import check_joints, limit_problem, one_coordinate_model
from .meshes import check_meshes, geometry_urdf
from .parameters import StandardParameterization
from .validation import MAX_JOINTS, MAX_LINKS, as_vector, check_urdf

if TYPE_CHECKING:  # pragma: no cover
    from .configuration import Kinematics

#: The project's own robot files (``urdf/``: installed with the package, see holoforce.resources).
PROJECT_URDF_DIR = data_dir("urdf")

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def project_robot_names() -> list[str]:
    """Names of the robots in the project's ``urdf/`` folder (file stems)."""
    return data_names("urdf", ".urdf")


def frame_views(views: dict, data: pin.Data, fid: int) -> tuple[np.ndarray, np.ndarray]:
    """(translation, rotation) of ``data.oMf[fid]`` as views that follow the data.

    Reading ``data.oMf[fid].translation`` builds a Python SE3 and an array each time (about
    a microsecond); these views are built once per data (kept in ``views``) and read whatever
    Pinocchio wrote last. Copy them before keeping them.
    """
    entry = views.get(fid)
    if entry is None or entry[0] is not data:
        placement = data.oMf[fid]
        entry = views[fid] = (data, placement.translation, placement.rotation)
    return entry[1], entry[2]


class Robot:
    """A rigid manipulator with fixed base, as Pinocchio models it.

    Every joint has one coordinate (nq = nv): revolute, prismatic, or continuous (a revolute
    joint without limits, see :mod:`holoforce.robot.joints`); other joints are refused.

    Attributes:
        model: the Pinocchio model (public: use it for anything this class does not wrap).
        data: the Pinocchio data that every method of this object computes into.
        name: a short name (URDF stem or example name).
        urdf_path: the URDF the model was built from, if any.
        package_dirs: folders that resolve ``package://`` mesh paths.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str = "",
        urdf_path: str | Path | None = None,
        package_dirs: Sequence[str | Path] = (),
        locked_joints: Sequence[str] = (),
        reference_q: np.ndarray | None = None,
    ) -> None:
        check_joints(model, name or model.name)
        self.model = model
        self.data = model.createData()
        self.name = name or model.name
        self.urdf_path = Path(urdf_path) if urdf_path is not None else None
        self.package_dirs = tuple(Path(p) for p in package_dirs)
        self.locked_joints = tuple(locked_joints)
        self._reference_q_full = reference_q
        self._frame_ids: dict[str, int] = {}
        self._visual_model: pin.GeometryModel | None = None
        self.missing_meshes: list = []  #: meshes of the URDF not found (see holoforce.robot.meshes)
        self._parameterization: StandardParameterization | None = None
        self._kinematics = None  # the default Kinematics of Configurations (see kinematics)
        # Per frame: (data, translation, rotation) views into data.oMf[fid] (see _frame_views).
        self._views: dict[int, tuple] = {}
        self._lower: tuple[np.ndarray, np.ndarray] | None = None  # see _lower_triangle

    # --- construction -----------------------------------------------------------------------

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        package_dirs: Sequence[str | Path] | str | Path | None = None,
        lock: Sequence[str] | None = None,
        name: str | None = None,
        *,
        max_links: int = MAX_LINKS,
        max_joints: int = MAX_JOINTS,
    ) -> Robot:
        """Build a robot from a URDF file.

        Args:
            path: the URDF file.
            package_dirs: folders that resolve ``package://`` paths (default: the file's
                grand-parent folder, which is where ``package://x_description`` usually lives;
                the given ones are searched first, then those). A mesh found in none of them
                is a :class:`~holoforce.robot.meshes.MissingMeshWarning` at once, and the 3-D
                view draws its link without it.
            lock: names of joints to lock at their neutral position (e.g. gripper fingers).
            name: a name for the robot (default: the file stem).
            max_links, max_joints: a larger URDF is refused before it is parsed
                (:class:`~holoforce.exceptions.ResourceLimitError`).
        """
        path = Path(path)
        if not path.is_file():
            raise URDFNotFoundError(f"URDF file not found: {path}")
        if isinstance(package_dirs, str | Path):
            package_dirs = [package_dirs]
        package_dirs = [Path(p) for p in package_dirs or ()]
        package_dirs += [p for p in (path.parent.parent, path.parent) if p not in package_dirs]
        model = urdf_model(path, max_links=max_links, max_joints=max_joints)
        if model.nq == 0:
            raise MalformedURDFError(f"URDF {path} defines no movable joint")
        model.name = name or path.stem
        reference_q = pin.neutral(model)
        if lock:
            model = _lock_joints(model, lock, reference_q, path)
        robot = cls(
            model,
            name=name or path.stem,
            urdf_path=path,
            package_dirs=package_dirs,
            locked_joints=lock or (),
            reference_q=reference_q,
        )
        robot.missing_meshes = check_meshes(path, robot.package_dirs)
        return robot

    @classmethod
    def from_example(
        cls,
        name: str,
        lock: Sequence[str] | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        base: str = "auto",
        **limits: int,
    ) -> Robot:
        """Build a robot of the installed ``example-robot-data`` by name ("panda", "ur5", ...).

        Args:
            name: an example name; :func:`holoforce.robot.examples.example_names` lists them.
            lock: joints to lock. For ``"panda"`` the default locks both fingers, which leaves
                the 7-DOF arm; pass ``lock=[]`` to keep them.
            base: ``"auto"`` refuses a floating-base robot (a quadruped, a humanoid: see
                :mod:`holoforce.robot.examples`) with :class:`FloatingBaseError`;
                ``"fixed"`` bolts its root link to the world on purpose.
        """
        example = find_example(name)
        if _check_base(base) == "auto" and example.floating:
            raise FloatingBaseError(
                f"robot {name!r} has a floating base (example-robot-data gives it a free-flyer "
                "root joint) and holoforce controls fixed-base arms only; to study it with its "
                'root link bolted to the world, set robot.base = "fixed" in the scenario '
                '(Robot.load(name, base="fixed"))'
            )
        if lock is None:
            lock = list(example.default_lock)
            if name.startswith("panda"):
                lock = ["panda_finger_joint1", "panda_finger_joint2"]
        dirs = [*(package_dirs or ()), example.package_dir.parent.parent, example.package_dir]
        return cls.from_urdf(example.urdf, dirs, lock=lock, name=name, **limits)

    @classmethod
    def load(
        cls,
        spec: str | Path,
        lock: Sequence[str] | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        base: str = "auto",
        **limits: int,
    ) -> Robot:
        """Load a robot from a URDF path, a name in the project's ``urdf/``, or an example name.

        The lookup order is: an existing file; ``urdf/<spec>.urdf`` of this project; an
        example-robot-data robot. An unknown name lists every valid one. ``package_dirs``:
        more folders that resolve the URDF's ``package://`` meshes (searched first).
        ``base``: ``"fixed"`` loads a floating-base example robot bolted to the world, which
        ``"auto"`` refuses (:meth:`from_example`); a URDF's root link is fixed in any case.
        ``limits``: ``max_links``, ``max_joints`` of :meth:`from_urdf`.
        """
        _check_base(base)
        path = Path(spec)
        if path.suffix == ".urdf" or path.is_file():
            return cls.from_urdf(path, package_dirs, lock=lock, **limits)
        project = PROJECT_URDF_DIR / f"{spec}.urdf"
        if project.is_file():
            return cls.from_urdf(project, package_dirs, lock=lock, **limits)
        try:
            return cls.from_example(
                str(spec), lock=lock, package_dirs=package_dirs, base=base, **limits
            )
        except UnknownRobotError:
            raise UnknownRobotError(
                f"unknown robot {str(spec)!r}: not a file, not in the project's urdf/ "
                f"({format_choices(project_robot_names())}) and not an example-robot-data robot "
                f"({format_choices(example_names(), limit=200)})"
            ) from None

    # --- sizes and names --------------------------------------------------------------------

    @property
    def nq(self) -> int:
        """Size of the configuration vector q."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Size of the velocity vector q̇ (equal to nq: one coordinate per joint)."""
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the movable joints, in the order of q."""
        return list(self.model.names)[1:]

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model."""
        return [f.name for f in self.model.frames]

    def frame_id(self, frame: str) -> int:
        """Index of a frame, or :class:`UnknownFrameError` listing the valid names."""
        try:
            return self._frame_ids[frame]
        except KeyError:
            pass
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            raise UnknownFrameError(
                f"robot {self.name!r} has no frame {frame!r}; its frames are: "
                f"{format_choices(self.frame_names, limit=500)}"
            )
        self._frame_ids[frame] = self.model.getFrameId(frame)
        return self._frame_ids[frame]

    def _frame_views(self, fid: int) -> tuple[np.ndarray, np.ndarray]:
        """(translation, rotation) of ``self.data.oMf[fid]``: views that follow the data."""
        return frame_views(self._views, self.data, fid)

    @property
    def kinematics(self) -> Kinematics:
        """The :class:`~holoforce.robot.Kinematics` that ``Configuration(robot, q)`` uses.

        For one-off configurations. A consumer that builds one every step owns its own
        (``Kinematics(robot)``); the methods of this class compute into :attr:`data`, which
        no ``Kinematics`` shares.
        """
        if self._kinematics is None:
            from .configuration import Kinematics

            self._kinematics = Kinematics(self)
        return self._kinematics

    def joint_id(self, joint: str) -> int:
        """Index of a joint in ``model.joints`` or :class:`UnknownJointError`."""
        if not self.model.existJointName(joint):
            raise UnknownJointError(
                f"robot {self.name!r} has no joint {joint!r}; its joints are: "
                f"{format_choices(self.joint_names)}"
            )
        return self.model.getJointId(joint)

    def neutral(self) -> np.ndarray:
        """The neutral configuration (zeros for revolute joints)."""
        return pin.neutral(self.model)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits (±π where unlimited)."""
        lo = np.maximum(self.model.lowerPositionLimit, -np.pi)
        hi = np.minimum(self.model.upperPositionLimit, np.pi)
        return rng.uniform(lo, hi)

    # --- checks -----------------------------------------------------------------------------

    def check_q(self, q) -> np.ndarray:
        """``q`` as a finite float vector of size nq (else a specific exception)."""
        return as_vector(q, self.nq, "q")

    def check_dq(self, dq, name: str = "dq") -> np.ndarray:
        """A velocity-sized vector as a finite float vector of size nv."""
        return as_vector(dq, self.nv, name)

    # --- dynamics ---------------------------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia M(q) (symmetric, from CRBA)."""
        q = self.check_q(q)
        M = pin.crba(self.model, self.data, q).copy()  # CRBA fills the upper triangle
        lower = self._lower_triangle()
        M[lower] = M.T[lower]
        return M

    def _lower_triangle(self) -> tuple[np.ndarray, np.ndarray]:
        """The indices below the diagonal of an nv × nv matrix (made once: ``np.triu`` of a
        7 × 7 matrix costs 20 times its CRBA)."""
        if self._lower is None:
            self._lower = np.tril_indices(self.nv, -1)
        return self._lower

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """Coriolis matrix C(q, q̇) in Christoffel form: Ṁ − 2C is skew-symmetric."""
        q, dq = self.check_q(q), self.check_dq(dq)
        return pin.computeCoriolisMatrix(self.model, self.data, q, dq).copy()

    def gravity(self, q) -> np.ndarray:
        """Generalised gravity g(q)."""
        q = self.check_q(q)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def bias(self, q, dq) -> np.ndarray:
        """Non-linear effects C(q, q̇)q̇ + g(q)."""
        q, dq = self.check_q(q), self.check_dq(dq)
        return pin.nonLinearEffects(self.model, self.data, q, dq).copy()

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """τ = M(q)q̈ + C(q, q̇)q̇ + g(q) (RNEA)."""
        q, dq, ddq = self.check_q(q), self.check_dq(dq), self.check_dq(ddq, "ddq")
        return pin.rnea(self.model, self.data, q, dq, ddq).copy()

    def friction(self, dq) -> np.ndarray:
        """Joint friction of the model: f(q̇) = F_v q̇ + F_c sign(q̇).

        ``F_v`` is ``model.damping`` and ``F_c`` is ``model.friction`` (the URDF's
        ``<dynamics damping friction>``). Pinocchio's dynamics leave both out. This is the
        model's friction, the counterpart of :attr:`parameterization` (Coulomb band 0); a
        regressor with a Coulomb band ε > 0 models F_c sat(q̇/ε) instead.
        """
        dq = self.check_dq(dq)
        return self.model.damping * dq + self.model.friction * np.sign(dq)

    # --- linear parameterisation (Property 4) -----------------------------------------------

    @property
    def parameterization(self) -> StandardParameterization:
        """The default regressor: standard parameters with per-joint friction (cached)."""
        if self._parameterization is None:
            self._parameterization = StandardParameterization(self, friction="joint")
        return self._parameterization

    def regressor(self, q, dq, u, du) -> np.ndarray:
        """Y(q, q̇, u, u̇) with Y θ = M(q) u̇ + C(q, q̇) u + g(q) + f(q̇) (:attr:`parameterization`)."""
        return self.parameterization.regressor(q, dq, u, du)

    def parameters(self) -> np.ndarray:
        """θ of :attr:`parameterization`: ten inertial parameters per body, F_v, F_c."""
        return self.parameterization.parameters()

    # --- frame kinematics -------------------------------------------------------------------

    def frame_placement(self, q, frame: str) -> pin.SE3:
        """World placement of a frame."""
        fid = self.frame_id(frame)
        q = self.check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.SE3(self.data.oMf[fid])

    def frame_position(self, q, frame: str) -> np.ndarray:
        """World position p(q) of a frame's origin (3,)."""
        return self.frame_placement(q, frame).translation.copy()

    def frame_rotation(self, q, frame: str) -> np.ndarray:
        """World orientation of a frame (3×3)."""
        return self.frame_placement(q, frame).rotation.copy()

    def frame_jacobian(self, q, frame: str) -> np.ndarray:
        """Frame Jacobian (6×nv, linear rows first) in LOCAL_WORLD_ALIGNED: ṗ = J[:3] q̇."""
        fid = self.frame_id(frame)
        q = self.check_q(q)
        return pin.computeFrameJacobian(self.model, self.data, q, fid, _LWA)

    def frame_jacobian_dot(self, q, dq, frame: str) -> np.ndarray:
        """Time derivative of :meth:`frame_jacobian` along q̇ (6×nv, LOCAL_WORLD_ALIGNED).

        The linear rows give the point's classical acceleration at q̈ = 0: p̈ = J q̈ + J̇ q̇.
        """
        fid = self.frame_id(frame)
        q, dq = self.check_q(q), self.check_dq(dq)
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, dq)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobianTimeVariation(self.model, self.data, fid, _LWA)

    # --- geometry (for drawing) -------------------------------------------------------------

    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry of the URDF (meshes resolved through ``package_dirs``), cached."""
        if self._visual_model is None:
            self._visual_model = self._build_geometry(pin.GeometryType.VISUAL)
        return self._visual_model

    def _build_geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        if self.urdf_path is None:
            return pin.GeometryModel()
        dirs = [str(p) for p in self.package_dirs]
        text = geometry_urdf(self.urdf_path, self.package_dirs)  # missing meshes left out
        if not self.locked_joints:
            return pin.buildGeomFromUrdfString(self.model, text, kind, None, dirs)
        full = urdf_model(self.urdf_path)
        geom = pin.buildGeomFromUrdfString(full, text, kind, None, dirs)
        ids = [full.getJointId(j) for j in self.locked_joints]
        _, reduced_geom = pin.buildReducedModel(full, geom, ids, self._reference_q_full)
        return reduced_geom

    # --- perturbed copies ---------------------------------------------------------------------

    def perturbed(self, name: str | None = None, **changes) -> Robot:
        """A copy of this robot built from a perturbed URDF (see :func:`perturb_urdf`).

        The URDF is rewritten with :func:`holoforce.robot.perturb.perturb_urdf` (keyword
        arguments ``link_lengths``, ``joint_origin_offsets``, ``mass_scale``,
        ``inertia_scale``, ``payload``, ``out_dir``) and loaded with the same package folders
        and locked joints.
        """
        from .perturb import perturb_urdf

        path = perturb_urdf(self, **changes)
        return Robot.from_urdf(
            path,
            package_dirs=list(self.package_dirs),
            lock=list(self.locked_joints),
            name=name or f"{self.name}_perturbed",
        )

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv})"


#: Values of ``base`` (Robot.load, the scenario key ``robot.base``).
BASES = ("auto", "fixed")


def _check_base(base: str) -> str:
    if base not in BASES:
        raise RobotModelError(f"base must be one of {format_choices(BASES)}, got {base!r}")
    return base


def urdf_model(
    path: Path, *, max_links: int = MAX_LINKS, max_joints: int = MAX_JOINTS
) -> pin.Model:
    """Pinocchio's model of a URDF, with continuous joints as revolute ones (robot.joints).

    Read first as XML (:func:`holoforce.robot.validation.check_urdf`): a URDF larger than
    ``max_links`` or ``max_joints``, or with an ``<inertial>`` that is not finite, is refused
    naming it before Pinocchio parses it.
    """
    check_urdf(path, max_links=max_links, max_joints=max_joints)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise MalformedURDFError(f"cannot parse URDF {path}: {limit_problem(path) or exc}") from exc
    return one_coordinate_model(model)


def _lock_joints(
    model: pin.Model, lock: Sequence[str], reference_q: np.ndarray, path: Path
) -> pin.Model:
    names = list(model.names)[1:]
    unknown = [j for j in lock if not model.existJointName(j)]
    if unknown:
        raise UnknownJointError(
            f"cannot lock {unknown} in {path}: no such joint; joints are {format_choices(names)}"
        )
    ids = [model.getJointId(j) for j in lock]
    reduced = pin.buildReducedModel(model, ids, reference_q)
    reduced.name = model.name
    return reduced
