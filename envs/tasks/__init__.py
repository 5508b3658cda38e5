"""Tasks: a folder each (``peg_in_hole/``: its config, episodes, rules and env) and an MJCF file
each (``envs/assets/tasks/``); ``base`` is what the generic env asks of one. Nothing is imported
here, so that the base imports ``envs.tasks.base`` without importing a task."""
