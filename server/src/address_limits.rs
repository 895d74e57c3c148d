//! Rate limits per client address, checked before a token is looked at: requests per second,
//! and a stricter budget of refused credentials, past which the address is blocked for a while
//! (guessing tokens, or flooding with bad ones, costs the server almost nothing).

use std::collections::HashMap;
use std::net::IpAddr;
use std::num::NonZeroU32;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use governor::clock::{Clock, DefaultClock};
use governor::{DefaultKeyedRateLimiter, Quota, RateLimiter};

use crate::config::Limits;

/// Addresses remembered at most; beyond it the ones no longer blocked are forgotten.
const MAX_BLOCKED: usize = 65_536;

/// Per-address limits, checked before a token is looked at.
pub struct AddressLimits {
    requests: DefaultKeyedRateLimiter<IpAddr>,
    failures: DefaultKeyedRateLimiter<IpAddr>,
    /// Addresses that spent their failed-authentication budget, until when.
    blocked: Mutex<HashMap<IpAddr, Instant>>,
}

impl AddressLimits {
    pub fn new(limits: &Limits) -> AddressLimits {
        let quota = |per_second: u32, burst: u32| {
            Quota::per_second(NonZeroU32::new(per_second).unwrap_or(NonZeroU32::MIN))
                .allow_burst(NonZeroU32::new(burst).unwrap_or(NonZeroU32::MIN))
        };
        AddressLimits {
            requests: RateLimiter::keyed(quota(limits.address_requests_per_second, limits.address_burst)),
            failures: RateLimiter::keyed(quota(limits.failed_auth_per_second, limits.failed_auth_burst)),
            blocked: Mutex::default(),
        }
    }

    /// `Err(seconds to wait)` when the address may not be served now.
    pub fn admit(&self, ip: IpAddr, now: Instant) -> Result<(), u64> {
        if let Some(until) = self.blocked.lock().expect("blocked lock").get(&ip)
            && *until > now
        {
            return Err((*until - now).as_secs().max(1));
        }
        self.requests
            .check_key(&ip)
            .map_err(|not_until| not_until.wait_time_from(DefaultClock::default().now()).as_secs().max(1))
    }

    /// A request from `ip` was refused for its credentials.
    pub fn failed(&self, ip: IpAddr, now: Instant) {
        if self.failures.check_key(&ip).is_ok() {
            return;
        }
        let mut blocked = self.blocked.lock().expect("blocked lock");
        if blocked.len() >= MAX_BLOCKED {
            blocked.retain(|_, until| *until > now);
        }
        // Blocked until the failure budget has refilled a little.
        blocked.insert(ip, now + Duration::from_secs(10));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_authentications_block_the_address_after_the_burst() {
        let limits = Limits {
            failed_auth_per_second: 1,
            failed_auth_burst: 3,
            ..Limits::default()
        };
        let a = AddressLimits::new(&limits);
        let (bad, good): (IpAddr, IpAddr) = ("10.0.0.1".parse().unwrap(), "10.0.0.2".parse().unwrap());
        let now = Instant::now();
        for _ in 0..4 {
            assert!(a.admit(bad, now).is_ok());
            a.failed(bad, now);
        }
        assert!(a.admit(bad, now).is_err(), "blocked after 3 failures");
        assert!(a.admit(good, now).is_ok(), "another address is not");
        assert!(
            a.admit(bad, now + Duration::from_secs(11)).is_ok(),
            "and the block ends"
        );
    }
}
