//! Attempts at invitation codes per client address, in memory: a sliding window of the
//! failed ones (unknown, expired, used-up or revoked codes), so that guessing codes from one
//! address soon stops being answered.

use std::collections::{HashMap, VecDeque};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Failed attempts per address allowed in a sliding window. Kept by the running service
/// (a restart forgets it, which only ever allows more).
#[derive(Debug)]
pub struct JoinAttempts {
    max_failures: usize,
    window: Duration,
    failures: Mutex<HashMap<String, VecDeque<Instant>>>,
}

/// An address over [`JoinAttempts`]'s limit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "too many invitation links that did not work from this address: try again in {} s",
    .retry_after.as_secs()
)]
pub struct TooManyAttempts {
    pub retry_after: Duration,
}

impl JoinAttempts {
    /// At most `max_failures` failed attempts per address within `window`; 0 means no limit.
    pub fn new(max_failures: usize, window: Duration) -> Self {
        Self {
            max_failures,
            window,
            failures: Mutex::new(HashMap::new()),
        }
    }

    /// Whether `address` may try a code at `now`.
    pub fn check(&self, address: &str, now: Instant) -> Result<(), TooManyAttempts> {
        if self.max_failures == 0 {
            return Ok(());
        }
        let mut failures = self.failures.lock().unwrap_or_else(|e| e.into_inner());
        self.forget_old(&mut failures, now);
        match failures.get(address) {
            Some(times) if times.len() >= self.max_failures => {
                let oldest = times.front().copied().unwrap_or(now);
                Err(TooManyAttempts {
                    retry_after: self
                        .window
                        .saturating_sub(now.saturating_duration_since(oldest))
                        .max(Duration::from_secs(1)),
                })
            }
            _ => Ok(()),
        }
    }

    /// Counts a failed attempt of `address` at `now`.
    pub fn failed(&self, address: &str, now: Instant) {
        if self.max_failures == 0 {
            return;
        }
        let mut failures = self.failures.lock().unwrap_or_else(|e| e.into_inner());
        self.forget_old(&mut failures, now);
        failures
            .entry(address.to_owned())
            .or_default()
            .push_back(now);
    }

    /// Drops the failures older than the window, and addresses with none left, so the map
    /// stays as small as the set of recent failing addresses.
    fn forget_old(&self, failures: &mut HashMap<String, VecDeque<Instant>>, now: Instant) {
        failures.retain(|_, times| {
            while times
                .front()
                .is_some_and(|t| now.saturating_duration_since(*t) >= self.window)
            {
                times.pop_front();
            }
            !times.is_empty()
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failures_are_counted_per_address_in_a_sliding_window() {
        let attempts = JoinAttempts::new(2, Duration::from_secs(600));
        let t0 = Instant::now();
        let minute = Duration::from_secs(60);
        assert!(attempts.check("10.0.0.1", t0).is_ok());
        attempts.failed("10.0.0.1", t0);
        attempts.failed("10.0.0.1", t0 + minute);
        let refused = attempts.check("10.0.0.1", t0 + 2 * minute).unwrap_err();
        assert_eq!(refused.retry_after, 8 * minute);
        assert!(
            refused.to_string().contains("try again in 480 s"),
            "{refused}"
        );
        assert!(attempts.check("10.0.0.2", t0 + 2 * minute).is_ok());
        assert!(attempts.check("10.0.0.1", t0 + 10 * minute).is_ok());
        assert!(JoinAttempts::new(0, minute).check("x", t0).is_ok());
    }
}
