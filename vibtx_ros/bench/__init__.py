"""
Benchmarks behind every speed claim, run by ``vibtx bench``.

Each module has ``run(quick=False) -> list[dict]`` returning records
``{"name", "ours_s", "peer", "peer_s", "ratio", "limit", "limit_s", "n",
"params"}`` (``ratio = peer_s / ours_s``), see :mod:`vibtx_ros.commands.bench`.
"""

__all__ = []
