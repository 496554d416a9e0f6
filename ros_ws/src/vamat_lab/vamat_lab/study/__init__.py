"""The study: does attention-guided sampling beat random? Collection, folds, results, report."""
