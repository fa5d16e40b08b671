"""Closed-form models: the paper's two-link arm and its six-parameter regressor."""

from .paper_two_link import PaperTwoLinkParameterization, paper_theta

__all__ = ["PaperTwoLinkParameterization", "paper_theta"]
