"""Evaluation: pure metric functions (retrieval, continual) and the runner that feeds them."""
