"""Learned models: the contact localisation model (CLM) and the tactile forward model (TFM).

torch is imported only inside these modules' functions and classes' construction, never at
``import strawpush``; install the ``[train]`` extra to use them.
"""
