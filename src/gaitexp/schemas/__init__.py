"""Typed config schemas: every config entry's dataclass, registered in Hydra's ConfigStore.

A stage class declares its entry; the schema is generated from its ``__init__`` signature, so
each parameter and its default are written once::

    @stage("estimator", "piecewise_sigmoid")
    class PiecewiseSigmoidEstimator(PhaseEstimator):
        def __init__(self, retraction: bool = True, ...): ...

and the YAML entry ``conf/estimator/piecewise_sigmoid.yaml`` starts with
``defaults: [/schema/estimator/piecewise_sigmoid@_here_, _self_]``, so a mistyped key or a wrong type fails
at compose time with a message naming it (``Key 'retracton' not in 'PiecewiseSigmoidConf'``).
"""
from .registry import as_dict, register_all, stage, stages

__all__ = ["stage", "stages", "as_dict", "register_all"]
