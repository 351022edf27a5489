import pytest

from mufric_ecu.canio.busload import classic_frame_bits, fd_frame_time_s


def test_classic_worst_case_matches_published_formula():
    # docs/references.md: 8-byte 11-bit frame 135 bits worst case; 29-bit 160
    assert classic_frame_bits(8) == 135
    assert classic_frame_bits(8, extended=True) == 54 + 64 + 13 + (54 + 64 - 1) // 4
    assert classic_frame_bits(0) == 34 + 13 + 33 // 4


@pytest.mark.parametrize("n,us", [(8, 125), (16, 165), (32, 247), (64, 407)])
def test_fd_worst_case_close_to_field_figures(n, us):
    # field-facts.md quotes 500k/2M worst-case figures from independent arithmetic; agree within 2 %
    assert fd_frame_time_s(n, 500e3, 2e6) * 1e6 == pytest.approx(us, rel=0.02)


def test_fd_without_brs_runs_all_nominal():
    assert fd_frame_time_s(8, 500e3, 2e6, brs=False) > fd_frame_time_s(8, 500e3, 2e6)
    assert fd_frame_time_s(8, 500e3, 500e3) == pytest.approx(fd_frame_time_s(8, 500e3, 2e6, brs=False))
