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


def test_set_files_with_a_huge_integer_or_deep_nesting_get_one_line(tmp_path):
    from alloc.runtime.files import load_set

    huge = tmp_path / "huge.json"
    huge.write_text('{"B": [[' + "9" * 400 + ', 0], [0, 1]], "u_min": [0, 0], "u_max": [1, 1]}')
    with pytest.raises(DataFileError, match=r"holds the integer 999999999999\.\.\. \(400 digits\), beyond float64's range"):
        load_set(huge)
    deep = tmp_path / "deep.json"
    deep.write_text('{"B": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(DataFileError, match=r"is nested too deeply to be a table of numbers"):
        load_set(deep)
    big = tmp_path / "big.json"
    big.write_text('{"B": [[1e400, 0], [0, 1]], "u_min": [0, 0], "u_max": [1, 1]}')  # json reads 1e400 as inf
    with pytest.raises(Exception, match=r"must be finite"):
        load_set(big)


def test_json_rows_must_be_numbers_not_text(tmp_path):
    path = tmp_path / "d.json"
    path.write_text('[["0.1", 0, 0]]')
    with pytest.raises(DataFileError, match=r"demands file '.*d.json' holds the text '0.1' where a number belongs"):
        load_rows(path, what="demands", key="demands")
    path.write_text('{"demands": [[true, 0, 0]]}')
    with pytest.raises(DataFileError, match=r"holds the text 'True' where a number belongs"):
        load_rows(path, what="demands", key="demands")
    path.write_text('{"demands": [[0.1, 0, 0]]}')
    assert load_rows(path, what="demands", key="demands").tolist() == [[0.1, 0.0, 0.0]]
