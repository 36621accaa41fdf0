"""``taskqp bench``: the controller step against the raw libraries, QP backends and peers, in one run.

* :mod:`~taskqp.bench.cases` — the cases (robot, joints, tasks, self-collision pairs) and the timed
  controller run, which records every step's state and QP for the replays;
* :mod:`~taskqp.bench.floor` — the honest floor: the same trajectory's raw library calls;
* :mod:`~taskqp.bench.backends` — the recorded QPs through each backend of taskqp's solver layer;
* :mod:`~taskqp.bench.peers` — pink in this process, TSID in a venv of its own (``tsid_worker.py``);
* :mod:`~taskqp.bench.link` — the simulated robot over Zenoh: round trip, lockstep speed, memory;
* :mod:`~taskqp.bench.report` — ``bench.json``, the plots and docs/performance.md.
"""
