//! The submissions-per-hour quota of a running service: a sliding hour of submission times
//! per caller, in memory.

use std::collections::{HashMap, VecDeque};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How many submissions each caller may make in a sliding hour: every submission runs an
/// ingest and the checks while the others wait, so one token must not keep that queue busy.
/// Kept in memory by the running service (a restart forgets it, which only ever allows more).
#[derive(Debug)]
pub struct SubmissionQuota {
    per_hour: usize,
    recent: Mutex<HashMap<String, VecDeque<Instant>>>,
}

/// A submission over [`SubmissionQuota`]'s limit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "at most {per_hour} submissions an hour per token: send this one again in {} s (or \
     submit more files at once)", .retry_after.as_secs()
)]
pub struct QuotaExceeded {
    pub per_hour: usize,
    /// When the oldest submission of the hour leaves the window.
    pub retry_after: Duration,
}

impl SubmissionQuota {
    const WINDOW: Duration = Duration::from_secs(3600);

    /// `per_hour` submissions a caller in any hour; 0 means no limit.
    pub fn new(per_hour: usize) -> Self {
        Self {
            per_hour,
            recent: Mutex::new(HashMap::new()),
        }
    }

    /// Counts a submission of `who` at `now`, or refuses it when the last hour already holds
    /// the limit.
    pub fn admit(&self, who: &str, now: Instant) -> Result<(), QuotaExceeded> {
        if self.per_hour == 0 {
            return Ok(());
        }
        let mut recent = self.recent.lock().unwrap_or_else(|e| e.into_inner());
        // Callers with nothing left in the window are forgotten, so the map stays as small
        // as the set of recent submitters.
        recent.retain(|_, times| {
            while times
                .front()
                .is_some_and(|t| now.saturating_duration_since(*t) >= Self::WINDOW)
            {
                times.pop_front();
            }
            !times.is_empty()
        });
        let times = recent.entry(who.to_owned()).or_default();
        if times.len() >= self.per_hour {
            let oldest = times.front().copied().unwrap_or(now);
            let retry_after = Self::WINDOW
                .saturating_sub(now.saturating_duration_since(oldest))
                .max(Duration::from_secs(1));
            return Err(QuotaExceeded {
                per_hour: self.per_hour,
                retry_after,
            });
        }
        times.push_back(now);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_caller_gets_its_own_sliding_hour() {
        let quota = SubmissionQuota::new(2);
        let t0 = Instant::now();
        let minute = Duration::from_secs(60);
        assert_eq!(quota.admit("v01", t0), Ok(()));
        assert_eq!(quota.admit("v01", t0 + 10 * minute), Ok(()));
        let refused = quota.admit("v01", t0 + 20 * minute).unwrap_err();
        assert_eq!(refused.retry_after, 40 * minute);
        assert!(
            refused
                .to_string()
                .contains("at most 2 submissions an hour"),
            "{refused}"
        );
        assert!(refused.to_string().contains("in 2400 s"), "{refused}");
        // A refusal is not counted, and another caller is not held back.
        assert_eq!(quota.admit("v02", t0 + 20 * minute), Ok(()));
        // An hour after the first, one place is free again.
        assert_eq!(quota.admit("v01", t0 + 60 * minute), Ok(()));
        assert!(quota.admit("v01", t0 + 61 * minute).is_err());
        assert_eq!(quota.admit("v01", t0 + 70 * minute), Ok(()));
    }

    #[test]
    fn zero_means_no_limit() {
        let quota = SubmissionQuota::new(0);
        let now = Instant::now();
        assert!((0..1000).all(|_| quota.admit("v01", now).is_ok()));
    }
}
