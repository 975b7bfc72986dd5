"""The independent plant: a discrete Cosserat rod (PyElastica) for synthetic experiments
and tests (optional dependency ``tendoscope[plant]``). Nothing in the physics layers imports
this package."""
