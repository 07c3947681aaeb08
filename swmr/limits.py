"""Size limits on everything a user gives swmr, each with its derivation.

Every limit is checked before the memory it bounds is allocated (a file's size
with ``stat`` before it is read, a heightmap's shape from the ``.npy`` header or
the ``.npz`` zip directory, the number of arm joints before the model is built),
so that a 2 kB scenario cannot take the machine's memory. The refusals are
:class:`swmr.errors.ParameterError` that give the numbers and the name of the
limit here.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from swmr.errors import InputFileError, ParameterError

# --- files ----------------------------------------------------------------------------------------

MAX_SCENARIO_BYTES = 1_000_000
"""Largest scenario (TOML) file, [bytes]: the issue's 1 MB. ``scenarios/paper.toml`` is 2.4 kB;
an arm trajectory of 10,000 waypoints of 6 joints written out in full is about 0.5 MB."""

MAX_TOML_DEPTH = 32
"""Deepest nesting of tables and arrays in a scenario file. The deepest key a scenario has
is ``arms[i].positions_deg[j]`` or ``robot.arms[i].link_inertias[j][k][l]`` (depth 6); 32
leaves room and keeps a hostile file (``a = [[[[...`` a million deep) far from the TOML
parser's recursion."""

MAX_HEIGHTMAP_CELLS = 50_000_000
"""Largest heightmap grid ``len(x) * len(y)``: the issue's "about 5e7". Its float64 heights
take 400 MB, plus one 400 MB copy when the file holds another dtype: under 1 GB on top of a
run (the paper's 1 s run peaks at 251 MB). The simulation queries four points per stage, so
the grid's size costs memory, not time."""

MAX_HEIGHTMAP_ARRAY_BYTES = 8 * MAX_HEIGHTMAP_CELLS
"""Largest single array in a heightmap file, decompressed, [bytes]: the grid at float64."""

MAX_HEIGHTMAP_FILE_BYTES = 2 * MAX_HEIGHTMAP_ARRAY_BYTES
"""Largest ``.npy`` / ``.npz`` file, and largest total decompressed size of an ``.npz``'s
arrays, [bytes]: z (at most :data:`MAX_HEIGHTMAP_ARRAY_BYTES`) with its axes x and y (whose
lengths multiply to z's size, so together at most half of it) and headers, with margin."""

MAX_NPZ_COMPRESSION_RATIO = 1100
"""Largest ratio of decompressed to compressed size of an ``.npz`` member. Deflate (the only
compression numpy writes) cannot exceed 1032:1, even on all-zero data; a member that
claims more is a zip bomb or a directory that lies."""

MAX_NPZ_MEMBERS = 64
"""Most members (arrays) in an ``.npz`` heightmap, which needs three (x, y, z). Bounds the
memory of reading the zip directory itself (about 1 kB per member)."""

MAX_CSV_BYTES = 100_000_000
"""Largest CSV heightmap, [bytes]. Its shortest row (``0,0,0`` and a newline) is 6 bytes, so
at most 1.7e7 rows, parsed into three float64 columns of 8 bytes: 400 MB, the memory of a
:data:`MAX_HEIGHTMAP_CELLS` grid. (Typical rows of 20-30 bytes give 3-5 million points; larger
grids belong in ``.npy`` or ``.npz``.)"""

# --- the robot ------------------------------------------------------------------------------------

PIN_DATA_BYTES_PER_NV3 = 32
"""Memory of one ``pinocchio.Data`` per cubed DOF count, [bytes]: it holds four ``nv^3``
float64 tensors (the second-order derivatives of RNEA). Measured with Pinocchio 4.1 by
``model.createData()``: +48 MB at nv = 110, +316 MB at nv = 210, +1009 MB at nv = 310 (and
2.9 s); 32 nv^3 is 43, 296 and 953 MB. At nv = 1010 (the issue's 1000-link arm) one Data
is 33 GB: that is where the 24 GB went, in ``RobotDynamics.__init__``."""

PIN_DATA_MEMORY_BUDGET = 1_100_000_000
"""Memory allowed for the ``pinocchio.Data`` objects of one run, [bytes]: about 1 GB, for four
of them (the dynamics, the plausibility checks, the wrench verification and the viewer
may each hold one)."""

MAX_DOF = 200
"""Most velocity DOF ``nv`` (6 base + 4 suspensions + all arm joints): the largest round
number with four Data of ``PIN_DATA_BYTES_PER_NV3 * nv^3`` within
:data:`PIN_DATA_MEMORY_BUDGET` (4 x 32 x 200^3 B = 1.02 GB). A step's cost grows like nv^2
(the mass matrix): 0.09 ms per evaluation at nv = 13 (the paper robot), 0.2 ms at 110,
1.2 ms at 310 (measured), so a run at this limit is about 20x slower than the paper's."""

MAX_ARM_JOINTS = MAX_DOF - 10
"""Most arm joints (= links) over all arms: :data:`MAX_DOF` less the base (6) and the four
suspensions."""

# --- time -----------------------------------------------------------------------------------------

REFERENCE_STEP_TIME = 200e-6
"""Wall time of one RK4 step of the paper robot, [s] (the issue's ~200 us/step)."""

MAX_RUN_WALL_TIME = 24 * 3600.0
"""Longest run swmr starts, [s] of wall time at :data:`REFERENCE_STEP_TIME` per step."""

MAX_STEPS = int(MAX_RUN_WALL_TIME / REFERENCE_STEP_TIME)
"""Most integration steps of a run, ``duration / dt``: 24 h at 200 us/step, 4.32e8 steps
(e.g. 2.16e6 s at the default 5 ms). Keeps the step count finite and the run bounded."""

MIN_DT = 1e-7
"""Smallest integration step, [s]. RK4's local error ``~(lambda dt)^5`` meets float64
round-off (1e-16) at ``lambda dt ~ 1e-3``; with wheel modes up to lambda = 1e4 rad/s (1.6 kHz,
far stiffer than any mobile robot; the paper's is 220 rad/s) that is dt = 1e-7 s. A smaller
step only adds round-off."""

OUTPUT_MEMORY_BUDGET = 2_000_000_000
"""Memory allowed for the output samples of one run, [bytes]."""

OUTPUT_COPIES = 3
"""Copies of each sample a run holds at its end: the recorded row, the result's arrays
(t, q, v, a) and its table, each about one row of float64."""

# --- what a step can resolve ----------------------------------------------------------------------

MIN_FEATURE_STEPS = 3.0
"""Fewest steps a wheel must take over a terrain feature (a bump's length, a wave's length, a
quintic rise) at the top speed: below 3 the step skips over it (refused)."""

WARN_FEATURE_STEPS = 10.0
"""Below this many steps per feature the feature is resolved coarsely (a warning)."""

MIN_SEGMENT_STEPS = 3.0
"""Fewest steps in a segment of an arm trajectory or a speed profile (refused below)."""

WARN_SEGMENT_STEPS = 10.0
"""Below this many steps per segment the quintic's acceleration is sampled coarsely (a warning)."""

# --- names ----------------------------------------------------------------------------------------

MAX_NAME_LENGTH = 100
"""Longest scenario name, [characters] (and at most 255 bytes of UTF-8, a file name's limit
on common file systems): it names the folder ``results/<name>/``."""


def output_row_floats(nq: int, nv: int, n_arm_joints: int, n_arms: int, tire: bool = False) -> int:
    """Floats in one recorded sample: t, q, v, a, 4 x (wheel z, ground, suspension, tire),
    the arm torques, 6 per arm of wrench, the 3 course-keeper forces, the 5 stability values,
    the :data:`swmr.channels.WHEEL_BLOCK` values of the derived channels and, with tire traction
    (``tire``), its 54 columns."""
    from swmr.channels import WHEEL_BLOCK  # here: swmr.channels imports swmr.params, which imports this module

    return 1 + nq + 2 * nv + 16 + n_arm_joints + 6 * n_arms + 3 + 5 + WHEEL_BLOCK + (54 if tire else 0)


def regular_file_size(path: str | os.PathLike, limit: int, what: str, limit_name: str) -> int:
    """Size of ``path`` in [bytes], refused unless it is a regular file of at most ``limit`` bytes.

    Checked with ``stat`` before anything is read, so that a directory, a FIFO (which would
    block), a device (``/dev/zero``, endless) or a huge file is refused at once.

    Raises:
        FileNotFoundError: If ``path`` does not exist.
        InputFileError: Naming the file, for anything but a regular file within the limit.
    """
    path = Path(path)
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a directory" if stat.S_ISDIR(st.st_mode) else
            "a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else
            "a character device" if stat.S_ISCHR(st.st_mode) else
            "a block device" if stat.S_ISBLK(st.st_mode) else
            "a socket" if stat.S_ISSOCK(st.st_mode) else "a special file"
        )
        raise InputFileError(path, f"is {kind}, not a regular file ({what} must be one)")
    if st.st_size > limit:
        raise InputFileError(path, f"has {st.st_size} bytes, more than {limit}, the limit of {what} ({limit_name})")
    return st.st_size


def read_bounded(path: str | os.PathLike, limit: int, what: str, limit_name: str) -> bytes:
    """The bytes of the regular file ``path``, refused if it has more than ``limit``.

    Reads at most ``limit + 1`` bytes, so that a file that grows, or whose ``stat`` size
    is wrong (``/proc``), cannot make the read endless.
    """
    regular_file_size(path, limit, what, limit_name)
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise InputFileError(path, f"has more than {limit} bytes, the limit of {what} ({limit_name})")
    return data
