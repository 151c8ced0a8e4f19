"""Typed config schemas: every config entry's dataclass, registered in Hydra's ConfigStore.

Implementation modules declare their schema next to the class it builds::

    @schema("estimator", "piecewise_sigmoid")
    @dataclass
    class PiecewiseSigmoidConf:
        _target_: str = "gaitexp.estimators.piecewise_sigmoid.PiecewiseSigmoidEstimator"
        retraction: bool = True

and the YAML entry ``conf/estimator/piecewise_sigmoid.yaml`` starts with
``defaults: [base_piecewise_sigmoid, _self_]``, so a mistyped key or a wrong type fails
at compose time with a message naming it.
"""
from .registry import register_all, schema

__all__ = ["schema", "register_all"]
