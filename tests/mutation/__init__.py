"""The project's mutation-testing harness (``harness``) and its named mutants (``mutants``);
run by ``scripts/mutation_score.py``, not collected by pytest (no ``test_`` files here)."""
