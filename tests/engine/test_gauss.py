"""The compiled legacy Gaussian draw (engine.core.gauss) against numpy's own, bit for bit."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from engine.core.gauss import MT_N, mt19937_seed, standard_normal_fill
from engine.turbulence import NoiseBank, NoiseNeed, draw_noise, draw_seeded, draw_streams

#: ``RandomState.get_state(legacy=True)``: ``("MT19937", key, pos, has_gauss, cached_gaussian)``.
LegacyState = tuple[str, np.ndarray, int, int, float]

SEEDS = (0, 1, 5489, 2**32 - 1, 3, 14, 159, 2_718_281_828, 1_234_567, 4_000_000_007)
# Around the 624-word blocks (156 candidate pairs each) and the kept second value of odd sizes;
# 427 000 is the long survey's three streams together.
SIZES = (0, 1, 2, 3, 4, 5, 155, 156, 157, 311, 312, 313, 623, 624, 625, 1249, 427_000)


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


def _state(rs: np.random.RandomState) -> LegacyState:
    return cast(LegacyState, rs.get_state(legacy=True))


def _kernel(seed: int, n: int) -> np.ndarray:
    _, key, pos, _, _ = _state(np.random.RandomState(seed))
    out = np.full(n, np.nan)
    standard_normal_fill(key, np.int64(pos), out)
    return out


@pytest.mark.parametrize("seed", SEEDS)
def test_kernel_equals_numpy_bit_for_bit(seed: int) -> None:
    for n in SIZES:
        want = np.random.RandomState(seed).standard_normal(n)
        got = _kernel(seed, n)
        assert np.array_equal(_bits(got), _bits(want)), (seed, n)


def test_random_seeds_and_sizes() -> None:
    rng = np.random.default_rng(20261218)
    for seed, n in zip(rng.integers(0, 2**32, 20), rng.integers(0, 5000, 20), strict=True):
        want = np.random.RandomState(int(seed)).standard_normal(int(n))
        assert np.array_equal(_bits(_kernel(int(seed), int(n))), _bits(want)), (seed, n)


def test_seeding_is_numpys() -> None:
    rng = np.random.default_rng(7)
    for seed in (*SEEDS, *(int(s) for s in rng.integers(0, 2**32, 50))):
        key = np.zeros(MT_N, np.uint32)
        mt19937_seed(np.int64(seed), key)
        _, want, pos, has_gauss, _ = _state(np.random.RandomState(seed))
        assert np.array_equal(key, want) and (pos, has_gauss) == (MT_N, 0), seed


def test_the_kernel_leaves_the_key_alone() -> None:
    _, key, _, _, _ = _state(np.random.RandomState(7))
    before = key.copy()
    standard_normal_fill(key, np.int64(MT_N), np.empty(2000))
    assert np.array_equal(key, before)


@pytest.mark.parametrize("words", [4, 8, 312, 620])
def test_a_state_part_read(words: int) -> None:
    """From a state ``words`` words into its block (after ``words / 2`` doubles): the kernel
    reads the rest of the block first, then twists, as numpy does."""
    rs = np.random.RandomState(42)
    rs.random_sample(words // 2)
    _, key, pos, has_gauss, _ = _state(rs)
    assert (pos, has_gauss) == (words, 0)
    out = np.empty(1001)
    standard_normal_fill(key, np.int64(pos), out)
    assert np.array_equal(_bits(out), _bits(rs.standard_normal(1001)))


def test_streams_and_bank_are_numpys_draws() -> None:
    """What the turbulence uses: RandomState(seed).standard_normal((n + 1, 2)) per stream."""
    seeds, n = (3, 14, 159), 7_000
    want = [np.random.RandomState(s).standard_normal((n + 1, 2)) for s in seeds]
    for got, ref in zip(draw_streams(seeds, n), want, strict=True):
        assert got.shape == (n + 1, 2)
        assert np.array_equal(_bits(got), _bits(ref))
    assert np.array_equal(_bits(draw_noise(seeds, n)), _bits(np.stack(want)))
    need = NoiseNeed(seeds, n)  # take() reads a plan's seeds only
    bank = NoiseBank([need])
    noise = bank.take(need)  # type: ignore[arg-type]
    assert noise is not None
    assert np.array_equal(_bits(noise), _bits(np.stack(want)))


def test_draw_seeded_refuses_what_it_cannot_fill() -> None:
    with pytest.raises(ValueError, match="C-contiguous float64"):
        draw_seeded(1, np.empty((10, 2))[:, 0])
    with pytest.raises(ValueError, match="C-contiguous float64"):
        draw_seeded(1, np.empty(10, np.float32))
    for seed in (-1, 2**32):  # numpy's check of the seed, and its message
        with pytest.raises(ValueError, match=r"Seed must be between 0 and 2\*\*32 - 1"):
            np.random.RandomState(seed)
        with pytest.raises(ValueError, match=r"Seed must be between 0 and 2\*\*32 - 1"):
            draw_seeded(seed, np.empty(10))
    with pytest.raises(TypeError):
        draw_seeded(1.5, np.empty(10))  # type: ignore[arg-type]


def test_numpy_integer_seeds() -> None:
    out = np.empty(11)
    draw_seeded(np.uint32(2**32 - 1), out)  # type: ignore[arg-type]
    assert np.array_equal(_bits(out), _bits(np.random.RandomState(2**32 - 1).standard_normal(11)))


def test_one_signature() -> None:
    """Every caller passes the same types (int64 seed and position, 1-D C arrays): one compiled
    signature, the one the service's warm-up compiles."""
    draw_streams((1, 2, 3), 10)
    bank_need = NoiseNeed((4, 5, 6), 10)
    NoiseBank([bank_need]).take(bank_need)  # type: ignore[arg-type]
    _kernel(1, 5)
    assert len(standard_normal_fill.signatures) == 1  # type: ignore[attr-defined]
    assert len(mt19937_seed.signatures) == 1  # type: ignore[attr-defined]
