"""Failed sign-ins per address: a lockout after the limit within the window, for its duration."""

import pytest

from houston.core.errors import ConfigError
from houston.server.console.signin_limit import MAX_ADDRESSES, SignInLimit, SignInLimiter


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_five_failures_in_a_minute_lock_an_address_out_for_a_minute():
    clock = Clock()
    limiter = SignInLimiter(SignInLimit(failures=5, window_s=60, lockout_s=60), clock)
    assert [limiter.fail("10.0.0.9") for _ in range(5)] == [False] * 4 + [True]
    assert limiter.locked("10.0.0.9") and not limiter.locked("10.0.0.8")
    clock.now = 59.0
    assert limiter.locked("10.0.0.9")
    clock.now = 60.5
    assert not limiter.locked("10.0.0.9") and limiter.recent_failures("10.0.0.9") == 0


def test_failures_spread_wider_than_the_window_never_lock():
    clock = Clock()
    limiter = SignInLimiter(SignInLimit(failures=3, window_s=10, lockout_s=60), clock)
    for _ in range(10):
        assert not limiter.fail("a")
        clock.now += 6.0
    assert not limiter.locked("a")


def test_the_table_of_addresses_stays_bounded():
    limiter = SignInLimiter(SignInLimit())
    for i in range(MAX_ADDRESSES + 10):
        limiter.fail(f"10.{i // 65536}.{i // 256 % 256}.{i % 256}")
    assert len(limiter._addresses) == MAX_ADDRESSES


@pytest.mark.parametrize("kwargs", [{"failures": 0}, {"window_s": 0}, {"lockout_s": float("nan")}])
def test_a_limit_out_of_range_is_a_config_error(kwargs):
    with pytest.raises(ConfigError):
        SignInLimit(**kwargs)
