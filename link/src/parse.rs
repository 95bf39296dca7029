//! Reading the link's command-line values: endpoints, times, rates and stalls. Every refusal is
//! an error message that says what to write instead; nothing panics.

use crate::config::{Rate, Stall};

/// `tcp/HOST:PORT` → `HOST:PORT` (what the socket calls resolve). Zenoh's endpoint metadata
/// (`?…`, `#…`) is refused: the link relays bytes and has nothing to do with it.
pub fn parse_endpoint(text: &str) -> Result<String, String> {
    let t = text.trim();
    let Some(addr) = t.strip_prefix("tcp/") else {
        return Err(format!(
            "`{text}`: the link relays TCP; give an endpoint like tcp/127.0.0.1:7447"
        ));
    };
    let valid = addr.rsplit_once(':').is_some_and(|(host, port)| {
        !host.is_empty() && port.parse::<u16>().is_ok() && !addr.contains(['?', '#', '/'])
    });
    if valid { Ok(addr.to_owned()) } else { Err(format!("`{text}`: expected tcp/HOST:PORT")) }
}

/// A wall-clock time (the link has no control period): the one duration parser of the CLI.
pub use slidewire_protocol::inject::parse_time;

/// A rate: `10mbit`, `1gbit`, `100kbit`, `64000bit` (bits per second) or `500kbyte`,
/// `2mbyte`, `1000byte` (bytes per second); decimal prefixes (k = 1000), as `tc` reads them; an
/// optional `/s`; case-insensitive. `0`, `none` or `unlimited`: no limit.
pub fn parse_rate(text: &str) -> Result<Rate, String> {
    let t = text.trim().to_ascii_lowercase();
    if matches!(t.as_str(), "0" | "none" | "unlimited") {
        return Ok(Rate::Unlimited);
    }
    let err = || {
        format!(
            "cannot read `{text}` as a rate: use e.g. `10mbit`, `1gbit`, `100kbit`, `500kbyte` \
             (k = 1000) or `none`"
        )
    };
    let t = t.strip_suffix("/s").unwrap_or(&t);
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let value: f64 = num.parse().map_err(|_| err())?;
    let bits_per_unit = match unit.trim() {
        "bit" => 1.0,
        "kbit" => 1e3,
        "mbit" => 1e6,
        "gbit" => 1e9,
        "byte" => 8.0,
        "kbyte" => 8e3,
        "mbyte" => 8e6,
        "gbyte" => 8e9,
        _ => return Err(err()),
    };
    let bits = value * bits_per_unit;
    // Below 1 bit/s a single chunk would take longer than any test or run; above 1 Tbit/s the
    // limit is no limit on any machine this runs on.
    if !(1.0..=1e12).contains(&bits) {
        return Err(format!("`{text}`: a rate must be between 1 bit/s and 1 Tbit/s, or `none`"));
    }
    Ok(Rate::BitsPerSecond(bits.round() as u64))
}

/// A stall: `P:DURATION`, e.g. `0.001:200ms` (each chunk, with probability P, holds its
/// direction for DURATION); `0` or `none`: no stalls.
pub fn parse_stall(text: &str) -> Result<Stall, String> {
    let t = text.trim();
    if matches!(t, "0" | "none") {
        return Ok(Stall::NONE);
    }
    let Some((p, d)) = t.split_once(':') else {
        return Err(format!("`{text}`: expected PROBABILITY:DURATION, e.g. 0.001:200ms"));
    };
    let probability: f64 = p
        .trim()
        .parse()
        .map_err(|_| format!("`{text}`: `{p}` is not a probability (a number in [0, 1])"))?;
    if !(0.0..=1.0).contains(&probability) {
        return Err(format!("`{text}`: the probability {probability} is not in [0, 1]"));
    }
    let duration = parse_time(d)?;
    Ok(Stall { probability, duration })
}

/// `--spin`: a time (as [`parse_time`]) of at most [`MAX_SPIN`](crate::config::MAX_SPIN).
pub fn parse_spin(text: &str) -> Result<std::time::Duration, String> {
    busy_time(text, crate::config::MAX_SPIN, "a spin")
}

/// `--poll`: a time (as [`parse_time`]) of at most [`MAX_POLL`](crate::config::MAX_POLL).
pub fn parse_poll(text: &str) -> Result<std::time::Duration, String> {
    busy_time(text, crate::config::MAX_POLL, "a poll")
}

/// A time a thread spends spinning: at most `most`.
fn busy_time(
    text: &str,
    most: std::time::Duration,
    what: &str,
) -> Result<std::time::Duration, String> {
    let time = parse_time(text)?;
    if time > most {
        return Err(format!("`{text}`: give at most {most:?} ({what} keeps a core busy)"));
    }
    Ok(time)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use std::time::Duration;

    use super::*;

    #[test]
    fn a_spin_and_a_poll_are_at_most_ten_milliseconds() {
        assert_eq!(parse_spin("10ms"), Ok(Duration::from_millis(10)));
        assert!(parse_spin("1s").unwrap_err().contains("at most 10ms"));
        assert_eq!(parse_poll("20us"), Ok(Duration::from_micros(20)));
        assert_eq!(parse_poll("0"), Ok(Duration::ZERO));
        let e = parse_poll("11ms").unwrap_err();
        assert!(e.contains("at most 10ms") && e.contains("a poll"), "{e}");
    }

    #[test]
    fn endpoints() {
        assert_eq!(parse_endpoint("tcp/127.0.0.1:7447").unwrap(), "127.0.0.1:7447");
        assert_eq!(parse_endpoint("tcp/[::1]:0").unwrap(), "[::1]:0");
        assert_eq!(parse_endpoint("tcp/robot-host:7447").unwrap(), "robot-host:7447");
        for bad in ["udp/1.2.3.4:5", "127.0.0.1:7447", "tcp/host", "tcp/:7447", "tcp/h:99999"] {
            assert!(parse_endpoint(bad).is_err(), "{bad}");
        }
        assert!(parse_endpoint("tcp/1.2.3.4:5#iface=lo").is_err());
    }

    #[test]
    fn times() {
        assert_eq!(parse_time("5ms").unwrap(), Duration::from_millis(5));
        assert_eq!(parse_time("250us").unwrap(), Duration::from_micros(250));
        assert_eq!(parse_time("1.5s").unwrap(), Duration::from_millis(1500));
        assert_eq!(parse_time("0").unwrap(), Duration::ZERO);
        for bad in ["5", "3samples", "-1ms", "5 parsecs", "", "2h"] {
            assert!(parse_time(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn rates() {
        assert_eq!(parse_rate("10mbit").unwrap(), Rate::BitsPerSecond(10_000_000));
        assert_eq!(parse_rate("1Gbit").unwrap(), Rate::BitsPerSecond(1_000_000_000));
        assert_eq!(parse_rate("100kbit/s").unwrap(), Rate::BitsPerSecond(100_000));
        assert_eq!(parse_rate("500kbyte").unwrap(), Rate::BitsPerSecond(4_000_000));
        assert_eq!(parse_rate("1.5mbit").unwrap(), Rate::BitsPerSecond(1_500_000));
        assert_eq!(parse_rate("none").unwrap(), Rate::Unlimited);
        assert_eq!(parse_rate("0").unwrap(), Rate::Unlimited);
        for bad in ["10", "10mbps", "10 megabits", "0bit", "0.1bit", "2tbit", "nan", "mbit"] {
            assert!(parse_rate(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn stalls() {
        let s = parse_stall("0.001:200ms").unwrap();
        assert_eq!((s.probability, s.duration), (0.001, Duration::from_millis(200)));
        assert_eq!(parse_stall("none").unwrap(), Stall::NONE);
        for bad in ["0.1", "1.5:10ms", "-0.1:10ms", "x:10ms", "0.1:10", "0.1:"] {
            assert!(parse_stall(bad).is_err(), "{bad}");
        }
    }
}
