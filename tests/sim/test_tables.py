"""The one writer of result files: atomic (old file or new, never a truncated one) and as readable as the umask
allows."""

from __future__ import annotations

import os
import stat

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from sim.tables import atomic_target, save_figure, umask, write_atomic  # noqa: E402


def test_a_figure_is_written_whole_with_the_umask_mode(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    path = save_figure(fig, tmp_path / "f.png")
    plt.close(fig)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the format follows the name, not the temporary's
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~umask()
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]


def test_a_writer_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    path = write_atomic(tmp_path / "t.csv", "old\n")
    with pytest.raises(KeyboardInterrupt), atomic_target(path) as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.csv"]
