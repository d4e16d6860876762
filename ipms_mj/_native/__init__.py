"""The compiled layer, fenced: numba code that reads raw memory, and MuJoCo's C globals.

- `ziggurat`: numpy's standard normal drawn in compiled code from a Generator's state.
- `noise`: each trial's noise step (`noise.step_noise`), shared by both plants.
- `mjlayout`: the mjData/mjModel byte offsets compiled code reads, checked on live objects.
- `pointers`: numba intrinsics on raw addresses.
- `context`: the apparatus callback's context, one C struct of named fields.
- `callback`: the apparatus's closed loop as MuJoCo's control callback.
- `mjlib`: the MuJoCo library's functions, its timer, and installing a control callback.
- `replay`: the closed loop's call pattern, and replaying a table of controls (the bench's).
- `jitcache`: the one build check of cached compiled code that inlines other modules.

Nothing outside `ipms_mj.plants`, `ipms_mj.plants.streams` and the bench imports from here.
"""
