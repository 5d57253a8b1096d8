"""The verbs of the `jaxto` command, one module each.

A verb module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``;
registering it is one line in ``VERBS``. Bad input raises ``ScenarioError`` (exit code 2).
"""
VERBS = ["plan", "sweep", "sensitivity", "reproduce", "robustness", "experiment", "render", "view"]
