"""CSV direction and demand files read exactly as written: a header of names, a BOM, and every bad cell named."""

from __future__ import annotations

import numpy as np
import pytest

from alloc.errors import DataFileError
from alloc.runtime.files import load_rows


def _csv(tmp_path, text, *, bom=False):
    path = tmp_path / "d.csv"
    path.write_bytes(("\ufeff" if bom else "").encode("utf-8") + text.encode("utf-8"))
    return path


def test_header_of_names_is_skipped_and_every_row_kept(tmp_path):
    rows = load_rows(_csv(tmp_path, "n_z,p_dot [rad/s^2],r_dot\n1,0,0\n0,1,0\n0,0,1\n"), what="directions", key="directions")
    np.testing.assert_array_equal(rows, np.eye(3))


def test_a_byte_order_mark_does_not_cost_a_row(tmp_path):
    rows = load_rows(_csv(tmp_path, "1,0,0\n0,1,0\n0,0,1\n", bom=True), what="directions", key="directions")
    assert rows.shape == (3, 3)
    rows = load_rows(_csv(tmp_path, "a,b,c\n1,0,0\n", bom=True), what="directions", key="directions")
    assert rows.shape == (1, 3)


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("1,0,x\n0,1,0\n0,0,1\n", "line 1, column 3 is 'x'"),
        ("1,0,0\n0,1,0\n0,0,1e\n", "line 3, column 3 is '1e'"),
        ("n_z,p_dot,r_dot\n1,0,0\n0,,1\n", "line 3, column 2 is ''"),
    ],
)
def test_any_unparsable_cell_is_an_error_naming_line_and_column(tmp_path, text, where):
    with pytest.raises(DataFileError, match=rf"demands file '.*d.csv': {where}, not a number"):
        load_rows(_csv(tmp_path, text), what="demands", key="demands")
