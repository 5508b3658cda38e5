"""Tasks: a module (a folder, once split) and an MJCF file each (``envs/assets/tasks/``); ``base``
is what the generic env asks of one. Nothing is imported here, so that the base can import
``envs.tasks.base`` without importing a task."""
