"""The sizes meojax accepts, checked where input arrives (the parser, the loaders, the planner)
before anything is allocated for it."""

MAX_FRAMES = 2**17
"""The longest motion meojax reads, edits or writes: 131,072 frames (18 minutes at 120 fps, over an
hour at 30 fps; longer than any take of the motion-capture datasets meojax reads). Kernels run on
clips padded to a power of two (`engine.length_bucket`), and this is the largest bucket: a motion
of this length is 48 MB in float32, its joint positions 35 MB more."""

MIN_FPS, MAX_FPS = 1.0, 1000.0
"""Frame rates a motion may have: mocap is captured at 24-480 fps."""

MAX_PROGRAM_CHARACTERS = 100_000
"""An MEO program is a few lines; a text longer than this is not one."""

MAX_FILE_NUMBER = 1e6
"""The largest magnitude of a number in a motion file: an offset or position in any unit a rig uses
(a kilometre in millimetres), an angle of thousands of turns."""

MAX_FILE_BYTES = 2**31
"""The largest motion file a loader reads (2 GiB), and the most a compressed array may unpack to."""
