"""The ``mission-energy`` console script's entry point (``[project.scripts]`` in pyproject.toml).

The script pip generates imports this module at its top. The worker processes ``serve`` spawns
run that script again as their ``__mp_main__`` (multiprocessing's spawn start re-runs the parent's
main file), so this module imports nothing: the command's own modules (:mod:`app.cli`, about
0.4 s of imports, httpx and the schemas among them) load only in the process that runs the
command, not in every worker.
"""

from __future__ import annotations


def main() -> int:
    """Run the ``mission-energy`` command (:func:`app.cli.main`)."""
    from app.cli import main as cli_main

    return cli_main()
