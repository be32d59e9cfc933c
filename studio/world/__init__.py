"""The world the planner plans in: the scene (``scene``, its file format ``scene_spec``, editing
``scene_edit``), the person (``human``), reach (``reach``), where an object lies (``placement``),
human grasp zones (``zones``), and what a user asks for and the world built from it (``request``,
``builder``)."""
