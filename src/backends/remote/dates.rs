//! The dates remotes speak, as seconds since the Unix epoch: HTTP's (`Thu, 17 Dec 2026
//! 01:02:03 GMT`, WebDAV's `getlastmodified`) and ISO 8601's (`2026-12-17T01:02:03.000Z`,
//! S3's `LastModified`) read, SigV4's (`20261217T010203Z`) written.

/// Days since 1970-01-01 of a civil date (Howard Hinnant's algorithm).
fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y.rem_euclid(400);
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

fn seconds(year: i64, month: i64, day: i64, h: i64, m: i64, s: i64) -> Option<u64> {
    let ok = (1..=12).contains(&month)
        && (1..=31).contains(&day)
        && (0..24).contains(&h)
        && (0..60).contains(&m)
        && (0..=60).contains(&s);
    if !ok {
        return None;
    }
    u64::try_from(days_from_civil(year, month, day) * 86_400 + h * 3_600 + m * 60 + s).ok()
}

fn hms(t: &str) -> Option<(i64, i64, i64)> {
    let mut it = t.splitn(3, ':');
    let h = it.next()?.parse().ok()?;
    let m = it.next()?.parse().ok()?;
    let s: &str = it.next()?;
    let s = s.split('.').next()?.parse().ok()?;
    Some((h, m, s))
}

/// An HTTP date (`Thu, 17 Dec 2026 01:02:03 GMT`).
pub(crate) fn http_date(s: &str) -> Option<u64> {
    let parts: Vec<&str> = s.split_whitespace().collect();
    let [_, day, month, year, time, "GMT"] = parts.as_slice() else {
        return None;
    };
    const MONTHS: [&str; 12] = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    let month = MONTHS.iter().position(|m| m == month)? as i64 + 1;
    let (h, m, sec) = hms(time)?;
    seconds(year.parse().ok()?, month, day.parse().ok()?, h, m, sec)
}

/// An ISO 8601 UTC time (`2026-12-17T01:02:03.000Z`).
pub(crate) fn iso8601(s: &str) -> Option<u64> {
    let (date, time) = s.strip_suffix('Z')?.split_once('T')?;
    let mut d = date.splitn(3, '-');
    let (y, mo, da) = (d.next()?, d.next()?, d.next()?);
    let (h, m, sec) = hms(time)?;
    seconds(
        y.parse().ok()?,
        mo.parse().ok()?,
        da.parse().ok()?,
        h,
        m,
        sec,
    )
}

/// The UTC year, month, day, hour, minute and second of a time in seconds since the Unix
/// epoch (Howard Hinnant's civil-from-days).
fn civil(unix_secs: u64) -> (i64, i64, i64, u64, u64, u64) {
    let days = i64::try_from(unix_secs / 86_400).unwrap_or(i64::MAX);
    let secs = unix_secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day, secs / 3_600, secs / 60 % 60, secs % 60)
}

/// SigV4's `YYYYMMDDTHHMMSSZ` of a time in seconds since the Unix epoch (UTC).
pub(crate) fn amz_date(unix_secs: u64) -> String {
    let (year, month, day, h, m, s) = civil(unix_secs);
    format!("{year:04}{month:02}{day:02}T{h:02}{m:02}{s:02}Z")
}

/// `YYYY-MM-DD HH:MM:SS UTC`, for people.
pub(crate) fn utc_time(unix_secs: u64) -> String {
    let (year, month, day, h, m, s) = civil(unix_secs);
    format!("{year:04}-{month:02}-{day:02} {h:02}:{m:02}:{s:02} UTC")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_dates_servers_send() {
        assert_eq!(
            http_date("Fri, 24 May 2013 00:00:00 GMT"),
            Some(1_369_353_600)
        );
        assert_eq!(iso8601("2013-05-24T00:00:00.000Z"), Some(1_369_353_600));
        assert_eq!(iso8601("2000-02-29T01:01:01Z"), Some(951_786_061));
        assert_eq!(iso8601("1970-01-01T00:00:00Z"), Some(0));
        assert_eq!(http_date("yesterday"), None);
        assert_eq!(iso8601("2013-13-24T00:00:00Z"), None);
    }

    #[test]
    fn formats_utc_dates() {
        assert_eq!(utc_time(1_797_916_723), "2026-12-22 05:18:43 UTC");
        assert_eq!(amz_date(0), "19700101T000000Z");
        assert_eq!(amz_date(1_369_353_600), "20130524T000000Z");
        assert_eq!(amz_date(951_782_400 + 3_661), "20000229T010101Z");
        assert_eq!(amz_date(1_798_761_599), "20261231T235959Z");
    }
}
