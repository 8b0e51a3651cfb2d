"""Workflow step kinds, one module each, every module exporting one :class:`~uavuq_bayes.
workflow.StepKind` named ``step``; ``pyproject.toml`` names them as entry points of the group
``uavuq_bayes.workflow_steps``. The library below them knows nothing of workflows."""
