//! File names of recordings: `recordings/<robot>-<controller>-<UTC time>.rrd`, and the UTC
//! stamps in them (computed here, without a date-time dependency).

use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

/// Seconds per day.
const DAY_S: u64 = 86_400;

/// `recordings/<robot>-<controller>-<UTC time>.rrd`, e.g.
/// `recordings/arm1-anfsmc-as-20261214T172300Z.rrd`.
pub fn default_rrd_path(robot: &str, controller: &str, at: SystemTime) -> PathBuf {
    PathBuf::from("recordings").join(format!("{robot}-{controller}-{}.rrd", utc_stamp(at)))
}

/// `YYYYMMDDThhmmssZ` for `at` (proleptic Gregorian, UTC).
pub fn utc_stamp(at: SystemTime) -> String {
    let secs = at.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / DAY_S) as i64, secs % DAY_S);
    // Days since 1970-01-01 to a civil date (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn utc_stamps() {
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        let t = UNIX_EPOCH + Duration::from_secs(1_797_269_000); // 2026-12-14T17:23:20Z
        assert_eq!(utc_stamp(t), "20261214T172320Z");
        let leap = UNIX_EPOCH + Duration::from_secs(951_782_400); // 2000-02-29
        assert_eq!(utc_stamp(leap), "20000229T000000Z");
        assert_eq!(
            default_rrd_path("arm1", "anfsmc-as", t),
            PathBuf::from("recordings/arm1-anfsmc-as-20261214T172320Z.rrd")
        );
    }
}
