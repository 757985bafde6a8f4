"""Learned models: the contact localisation model (CLM) and the tactile forward model (TFM).

The networks (:mod:`~strawpush.models.clm`, :mod:`~strawpush.models.tfm`), their training
tasks (``clm_task``, ``tfm_task``), the one trainer (:mod:`~strawpush.models.train`), the
checkpoint format and the one weights door ``load_model``
(:mod:`~strawpush.models.checkpoints`), the models at control time in ONNX Runtime
(:mod:`~strawpush.models.fast_step`; their graphs, in memory or as ``.onnx`` files:
:mod:`~strawpush.models.onnx_files`) and the shipped weights (:mod:`~strawpush.models.weights`).

This is the torch layer: its modules import torch when they are imported. The package itself
imports none of them, so ``import strawpush.models`` stays cheap; :mod:`~strawpush.models.weights`
and :mod:`~strawpush.models.tasks` load no torch either.
"""
