"""Independent seeded jobs (trials, data shards, evaluation scenes) on one or many workers.

:func:`~decograsp.jobs.executor.run_jobs` runs a job function over a list of jobs in the
calling process (one worker, today's behaviour), in local worker processes
(:mod:`decograsp.jobs.local`) or as Ray tasks (:mod:`decograsp.jobs.ray_backend`). A job's
result depends only on the job (its seed and settings), never on the worker or the order,
so every backend gives the serial run's results; callers merge them in job order.
"""
