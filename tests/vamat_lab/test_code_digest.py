"""Code digests: comments and docstrings do not count, code does, and a module's imports are followed."""

from __future__ import annotations

from pathlib import Path

from vamat_lab.study import code_digest


def test_fingerprints_ignore_comments_and_docstrings_but_not_code(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text('"""Doc."""\n\n\ndef f(x):\n    """Say why."""\n    return x + 1  # one\n')
    first = code_digest.source_fingerprint(module)
    module.write_text('"""Other doc."""\n\n\ndef f(x):\n    return x + 1\n')
    assert code_digest.source_fingerprint(module) == first
    module.write_text('"""Doc."""\n\n\ndef f(x):\n    return x + 2\n')
    assert code_digest.source_fingerprint(module) != first
    config = tmp_path / "c.yaml"
    config.write_text("a: 1  # the one\nb: [2, 3]\n")
    first = code_digest.source_fingerprint(config)
    config.write_text("# header\nb: [2, 3]\na: 1\n")
    assert code_digest.source_fingerprint(config) == first
    interface = tmp_path / "X.msg"
    interface.write_text("# A point.\nfloat64 x  # metres\n")
    assert code_digest.source_fingerprint(interface) == b"float64 x"


def test_the_folds_code_digest_covers_what_study_run_imports_and_not_the_report() -> None:
    modules = code_digest.imported_modules("vamat_lab.study.run")
    assert {
        "vamat_lab.study.run",
        "vamat_lab.study.fold_tasks",
        "vamat_lab.study.fold_store",
        "vamat_lab.study.settings",
        "vamat_classify.core.training",
        "vamat_classify.core.models",
        "vamat_classify.core.signal_baseline",
        "vamat_classify.dataset_cache",
    } <= set(modules)
    # the report is written from the folds: changing it must not train them again
    report = {
        f"vamat_lab.study.{name}"
        for name in (
            "report",
            "report_numbers",
            "report_tables",
            "report_plots",
            "report_prose",
            "report_format",
            "paper_numbers",
            "results",
            "adaptive",
            "adaptive_figures",
            "calibration_section",
            "probing",
            "fold_models",
        )
    }
    assert not report & set(modules)
    assert code_digest.module_digest("vamat_lab.study.run") != code_digest.module_digest(
        "vamat_classify.core.training"
    )
