"""Command-line layer: one module per executable (``simulate``, ``sil``, ``evaluate``,
``replay`` ...). Each parses arguments and calls the layers below. A CLI module never
imports another CLI module.
"""
