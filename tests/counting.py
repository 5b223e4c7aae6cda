"""A test helper: a callable that records the paths of the tasks it runs, then runs them."""


class Counting:
    """Wraps a task runner (`fitting.batch.run_task`) and records each task's path in ``paths``."""

    def __init__(self, function):
        self.function, self.paths = function, []

    def __call__(self, task):
        self.paths.append(task.path)
        return self.function(task)
