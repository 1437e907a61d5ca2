"""The paper's figures (2, 4, 6, 7 and 8) drawn from :class:`~mm_phri_env.paper.logs.RunLog` data.

Every function builds a :class:`matplotlib.figure.Figure` on an Agg canvas (no pyplot, no global
backend switch, nothing left open), saves it when ``path`` is given and returns it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from os import PathLike
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from mm_phri_env.exceptions import InvalidParameterError, InvalidShapeError, UnknownNameError
from mm_phri_env.paper.logs import RunLog, half_masks
from mm_phri_env.redundancy import M_A, PRESETS, activation

DPI = 150

#: Display name and colour of each method (Fig. 6: MPP red, Experiment 1 blue, Experiment 2 green).
METHOD_STYLE: dict[str, tuple[str, str]] = {
    "mpp": ("MPP", "tab:red"),
    "pg-exp1": ("PG, Experiment 1", "tab:blue"),
    "pg-exp2": ("PG, Experiment 2", "tab:green"),
    "pg-exp3-simple": ("PG, Experiment 3 (simple W_m)", "tab:purple"),
    "pg-exp3-dynamic": ("PG, Experiment 3 (dynamic W_m)", "tab:orange"),
    "pg-physical": ("PG, physical experiment", "k"),
}
#: Short names for snapshot titles.
SHORT_NAME = {"mpp": "MPP", "pg-exp1": "PG Exp. 1", "pg-exp2": "PG Exp. 2",
              "pg-exp3-simple": "PG Exp. 3 simple", "pg-exp3-dynamic": "PG Exp. 3 dynamic"}
#: Row labels of Fig. 6: joint name and the unit of its speed.
JOINT_LABELS = (
    ("platform y", "m/s"),
    ("platform x", "m/s"),
    ("arm R1", "rad/s"),
    ("arm R2", "rad/s"),
    ("arm R3", "rad/s"),
)
#: Table 1 presets drawn in Fig. 2: legend label → resolver preset holding its β and τ.
ACTIVATION_PRESETS = (
    ("Experiment 1", "pg-exp1"),
    ("Experiment 2", "pg-exp2"),
    ("Experiment 3", "pg-exp3-simple"),
    ("Physical (UR10e)", "pg-physical"),
)


def _new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _finish(fig: Figure, path: str | PathLike[str] | None) -> Figure:
    if path is not None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p, dpi=DPI)
    return fig


def figure2_activation(path: str | PathLike[str] | None = None, m_max: float = 2.0) -> Figure:
    """Fig. 2: the activation γ = β^((m − m_a)/τ) of the four Table 1 presets over m ∈ [0, m_max].

    Args:
        path: Where to save the image (the format follows the suffix); ``None`` saves nothing.
        m_max: Upper end of the manipulability axis.

    Returns:
        The figure (one axes).
    """
    m = np.linspace(0.0, m_max, 401)
    fig = _new_figure((6.0, 4.0))
    ax = fig.add_subplot()
    for label, preset in ACTIVATION_PRESETS:
        beta, tau = PRESETS[preset][1]["beta"], PRESETS[preset][1]["tau"]
        ax.plot(m, activation(m, beta, tau), lw=2, label=f"{label}: β = {beta:g}, τ = {tau:g}")
    ax.set_xlim(0.0, m_max)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("manipulability m")
    ax.set_ylabel(r"activation $\gamma$ [-]")
    ax.set_title(rf"Activation $\gamma = \beta^{{(m - m_a)/\tau}}$, $m_a$ = {M_A:g}")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    return _finish(fig, path)


def figure6_velocities(
    logs: Mapping[str, RunLog],
    path: str | PathLike[str] | None = None,
    methods: Sequence[str] = ("mpp", "pg-exp1", "pg-exp2"),
    alpha: float = 0.15,
    marker_size: float = 4.0,
) -> Figure:
    """Fig. 6: |q̇_i| against m, one row per joint and one column per method.

    Transparent markers show where a method spends its time: dense regions come out darker.

    Args:
        logs: Method name → log; must hold every name in ``methods``.
        path: Where to save the image; ``None`` saves nothing.
        methods: Columns, left to right.
        alpha: Marker opacity in (0, 1].
        marker_size: Scatter marker area [pt²].

    Returns:
        The figure (5 × len(methods) axes; rows share their y axis, all share x).

    Raises:
        UnknownNameError: if a method in ``methods`` has no log.
        InvalidParameterError: if ``methods`` is empty.
    """
    if not methods:
        raise InvalidParameterError("methods must name at least one log")
    for name in methods:
        if name not in logs:
            raise UnknownNameError("log", name, logs)
    n_cols = len(methods)
    fig = _new_figure((3.0 * n_cols + 0.6, 9.0))
    axes = fig.subplots(len(JOINT_LABELS), n_cols, sharex=True, sharey="row", squeeze=False)
    m_hi = max(float(logs[name].m.max()) for name in methods)
    for col, name in enumerate(methods):
        log = logs[name]
        label, colour = METHOD_STYLE.get(name, (name, "k"))
        speeds = np.abs(log.qdot)
        for row, (joint, unit) in enumerate(JOINT_LABELS):
            ax = axes[row, col]
            ax.scatter(log.m, speeds[:, row], s=marker_size, color=colour, alpha=alpha,
                       edgecolors="none", rasterized=True)
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(label, color=colour)
            if col == 0:
                ax.set_ylabel(f"{joint}\n$|\\dot{{q}}_{{{row + 1}}}|$ [{unit}]")
            if row == len(JOINT_LABELS) - 1:
                ax.set_xlabel("manipulability m")
    axes[0, 0].set_xlim(0.0, 1.05 * m_hi if m_hi > 0 else 1.0)
    for row in range(len(JOINT_LABELS)):
        axes[row, 0].set_ylim(bottom=0.0)
    fig.suptitle("Absolute joint velocity against arm manipulability")
    return _finish(fig, path)


def figure7_manipulability(
    simple: RunLog, dynamic: RunLog, path: str | PathLike[str] | None = None
) -> Figure:
    """Fig. 7: m over time for Experiment 3 with simple and with dynamic secondary weights.

    The dashed line marks the time midpoint that claim C4 splits at (see
    :func:`mm_phri_env.paper.logs.half_masks`).

    Args:
        simple: The ``pg-exp3-simple`` log.
        dynamic: The ``pg-exp3-dynamic`` log.
        path: Where to save the image; ``None`` saves nothing.

    Returns:
        The figure (one axes).
    """
    _, _, t_mid = half_masks(simple, dynamic)
    fig = _new_figure((7.0, 3.8))
    ax = fig.add_subplot()
    ax.plot(simple.t, simple.m, lw=1.5, color=METHOD_STYLE["pg-exp3-simple"][1],
            label="simple secondary weights")
    ax.plot(dynamic.t, dynamic.m, lw=1.5, color=METHOD_STYLE["pg-exp3-dynamic"][1],
            label="dynamic secondary weights")
    t0 = min(simple.t[0], dynamic.t[0])
    t1 = max(simple.t[-1], dynamic.t[-1])
    ax.axvline(t_mid, color="0.3", ls="--", lw=1)
    for x, text in (((t0 + t_mid) / 2, "first half"), ((t_mid + t1) / 2, "second half")):
        ax.text(x, 1.01, text, transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                color="0.3")
    ax.set_xlim(t0, t1 if t1 > t0 else t0 + 1.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("manipulability m")
    ax.set_title("Experiment 3: manipulability with simple vs dynamic secondary weights", pad=16)
    ax.grid(alpha=0.3)
    ax.legend(frameon=False, loc="lower left")
    return _finish(fig, path)


#: The key to the overlays the environment draws into its frames.
FIGURE4_CAPTION = ("Top view. Grey: the intended path; orange: the end-effector trace; "
                   "blue links, red last link; white disc: the arm base on the platform.")


def figure4_snapshots(
    frames: Mapping[str, Sequence[np.ndarray]],
    steps: Sequence[int],
    path: str | PathLike[str] | None = None,
    caption: str | None = FIGURE4_CAPTION,
) -> Figure:
    """Fig. 4: rendered frames, one row per method and one column per step.

    Args:
        frames: Method name → one RGB(A) image (H, W, 3 or 4) per entry of ``steps``, uint8 or
            floats in [0, 1]. Rows follow the mapping's order.
        steps: Control-step index of each column (used in the titles).
        path: Where to save the image; ``None`` saves nothing.
        caption: A key to the overlays, printed under the grid (None: none).

    Returns:
        The figure (len(frames) × len(steps) axes, axes hidden).

    Raises:
        InvalidParameterError: if ``frames`` or ``steps`` is empty.
        InvalidShapeError: if a method has a different number of frames than ``steps`` or a frame is
            not an image.
    """
    if not frames or not steps:
        raise InvalidParameterError("figure4_snapshots needs at least one method and one step")
    for name, seq in frames.items():
        if len(seq) != len(steps):
            raise InvalidShapeError(
                f"frames[{name!r}] has {len(seq)} images but steps has {len(steps)} entries")
        for img in seq:
            a = np.asarray(img)
            if a.ndim != 3 or a.shape[2] not in (3, 4):
                raise InvalidShapeError(f"frames[{name!r}] holds an image of shape {a.shape}; "
                                        "expected (H, W, 3) or (H, W, 4)")
    first = np.asarray(next(iter(frames.values()))[0])
    aspect = first.shape[0] / first.shape[1]
    n_rows, n_cols = len(frames), len(steps)
    fig = _new_figure((3.2 * n_cols, 3.2 * aspect * n_rows + (0.7 if caption else 0.4)))
    axes = fig.subplots(n_rows, n_cols, squeeze=False)
    for r, (name, seq) in enumerate(frames.items()):
        for c, (img, step) in enumerate(zip(seq, steps, strict=True)):
            ax = axes[r, c]
            ax.imshow(np.asarray(img))
            ax.set_title(f"{SHORT_NAME.get(name, name)}, step {int(step)}")
            ax.set_axis_off()
    if caption:
        fig.supxlabel(caption, fontsize=9)
    return _finish(fig, path)


def figure8_physical(
    log: RunLog,
    path: str | PathLike[str] | None = None,
    alpha: float = 0.25,
    marker_size: float = 5.0,
) -> Figure:
    """Fig. 8: |q̇_i| against m for the platform joints (orange) and the UR10e joints (black).

    The commanded ("software") joint velocities of a physical-preset run on the UR10e, one panel
    per joint, as the paper plots them: the platform's translations first, then the arm's joints
    1–6 (shoulder pan, shoulder lift, elbow, wrists 1–3).

    Args:
        log: A run log of the mobile UR10e (any number of joints; the first ``n_platform`` are
            drawn in orange).
        path: Where to save the image; ``None`` saves nothing.
        alpha: Marker opacity in (0, 1].
        marker_size: Scatter marker area [pt²].

    Returns:
        The figure (one axis per joint, in two rows, sharing x).
    """
    n = len(log.joint_names)
    cols = (n + 1) // 2
    fig = _new_figure((2.6 * cols + 0.4, 5.6))
    axes = fig.subplots(2, cols, sharex=True, squeeze=False)
    speeds = np.abs(log.qdot)
    m_hi = float(log.m.max())
    for j in range(2 * cols):
        ax = axes[j // cols, j % cols]
        if j >= n:
            ax.set_visible(False)
            continue
        platform = j < log.n_platform
        unit = "m/s" if platform else "rad/s"
        colour = "tab:orange" if platform else "k"
        ax.scatter(log.m, speeds[:, j], s=marker_size, color=colour, alpha=alpha,
                   edgecolors="none", rasterized=True)
        ax.grid(alpha=0.3)
        name = log.joint_names[j].replace("_", " ")
        label = name if platform else f"joint {j - log.n_platform + 1}: {name}"
        ax.set_title(label, fontsize=9, color=colour)
        ax.set_ylabel(f"$|\\dot{{q}}|$ [{unit}]", fontsize=8)
        ax.set_ylim(bottom=0.0)
        if j // cols == 1:
            ax.set_xlabel("manipulability m")
    axes[0, 0].set_xlim(0.0, 1.05 * m_hi if m_hi > 0 else 1.0)
    style = METHOD_STYLE.get(log.method, (log.method, "k"))[0]
    fig.suptitle(f"UR10e on the swerve base, edge and back: |q̇| against m ({style})")
    return _finish(fig, path)
