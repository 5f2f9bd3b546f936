"""Numerical checks of the paper's claims (pure: a Generator in, tables out)."""
