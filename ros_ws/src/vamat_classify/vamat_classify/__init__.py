"""Material classifiers, training, evaluation and fusion of vamat."""
