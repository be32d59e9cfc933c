# Handover Studio planner configuration: overrides only.
#
# Every key has its default, with its unit, in one place: the pydantic models in studio/config.py
# (PlannerConfig and its sections grasps, gc5, human, ik, motion, handover, limits). Put here only
# what you change; `hstudio config` prints the effective configuration (defaults merged with this
# file) as YAML. Units: metres, seconds, radians; degrees where a key ends in _deg.
#
# A section given here replaces only the keys it names, e.g.
#
# grasps:
#   surface_sample_spacing: 0.004   # m; surface samples for ray-cast sites on curved parts
# gc5:
#   weights:
#     safety: 2.0
