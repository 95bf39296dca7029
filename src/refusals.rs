//! The router's refusals, at the default log level.
//!
//! zenoh 1.10.2 decides every message against the access-control rules and logs the decision at
//! trace level (`zenoh::net::routing::interceptor::access_control`), and a refused login at debug
//! level (`zenoh_transport::unicast::establishment`): at the default level an operator sees
//! neither. This layer reads those events (its own filter enables just these two targets) and
//! logs each refusal as a WARN line of `slidewire::router` that says who (the session's zenoh id
//! and the ACL subject it matched: user, certificate CN, interface), what (`Put (ingress)`,
//! `Declare Subscriber (egress)`, …) and on which key: the first of each (who, what, key), then
//! every 1000th more with the running count ([`Throttle`]); [`log_summary`] logs the totals when the router stops.
//!
//! A refused login names the user it was for and the address it came from, which zenoh 1.10.2
//! does not log: our copy of zenoh-transport (third_party/zenoh-transport) adds both to its
//! debug message, `Refused a link from <locator>: … Invalid password for user "<name>".`.
//! Counts are kept per (reason, user) for known users (a bounded set: the router's dictionary)
//! and per reason alone for unknown ones (their names come from the network and could grow the
//! book without bound); the address is the one of the refusal told. The keys and session ids of
//! refused messages come from the network too: the book holds `MOST_KINDS` kinds and
//! `MOST_SUBJECTS` sessions' subjects at most, and counts every refusal of a kind beyond them
//! under one "other" line.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Mutex;

use slidewire_protocol::throttle::Throttle;
use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::filter::Targets;
use tracing_subscriber::layer::{Context, Layer};

/// Where zenoh logs access-control decisions (trace).
const ACL_TARGET: &str = "zenoh::net::routing::interceptor::access_control";
/// Where zenoh logs a failed session establishment (debug).
const LOGIN_TARGET: &str = "zenoh_transport::unicast::establishment";
/// One kind of refusal, as it is counted and told.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// `who` (zenoh id and ACL subject) may not `action` on `key`.
    Message { who: String, action: String, key: String },
    /// A login refused for `reason`; `user` for a user the router knows (a wrong password),
    /// empty for an unknown one.
    Login { reason: String, user: String },
    /// Any refusal of a kind the full book had no room for.
    Other,
}

/// Most kinds of refusal the book counts apart (a client refused on made-up keys, or from many
/// sessions, cannot grow the router's memory without bound); the others count as [`Kind::Other`].
const MOST_KINDS: usize = 4096;
/// Most sessions whose ACL subject the book remembers (a session beyond them is told by its id).
const MOST_SUBJECTS: usize = 4096;

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Message { who, action, key } => write!(f, "{who} may not {action} on {key}"),
            Self::Login { reason, user } if user.is_empty() => write!(f, "a login: {reason}"),
            Self::Login { reason, user } => write!(f, "a login of user {user}: {reason}"),
            Self::Other => write!(
                f,
                "a refusal of another kind (more than {MOST_KINDS} kinds: the rest are counted here)"
            ),
        }
    }
}

/// Refusals counted so far, and when each count was last told, by (who, what, key); and the
/// subject each zenoh id matched.
struct Book {
    counts: BTreeMap<Kind, (u64, Throttle)>,
    subjects: BTreeMap<String, String>,
}

static BOOK: Mutex<Book> = Mutex::new(Book::new());

impl Book {
    const fn new() -> Self {
        Self { counts: BTreeMap::new(), subjects: BTreeMap::new() }
    }

    /// Counts one refusal: its kind (as told), its count so far, whether it is due to be told,
    /// and for a login, whose it was and from where.
    fn count(&mut self, refusal: Refusal) -> (Kind, u64, bool, Option<String>) {
        let mut told_login = None;
        let kind = match refusal {
            Refusal::Message { zid, subject, action, key } => {
                // zenoh names the subject on a decision's first computation, not when cached.
                let subject = match subject {
                    Some(s)
                        if self.subjects.len() < MOST_SUBJECTS
                            || self.subjects.contains_key(&zid) =>
                    {
                        self.subjects.insert(zid.clone(), s.clone());
                        s
                    }
                    Some(s) => s,
                    None => self.subjects.get(&zid).cloned().unwrap_or_default(),
                };
                let who = if subject.is_empty() { zid } else { format!("{zid} ({subject})") };
                Kind::Message { who, action, key }
            }
            Refusal::Login { reason, user, from } => {
                let shown = user.as_deref().unwrap_or("(not named)");
                let from = from.as_deref().unwrap_or("(not named)");
                told_login = Some(format!("user {shown} from {from}"));
                // Only known users count apart (see the module's doc).
                let user =
                    if known_user(&reason) { user.unwrap_or_default() } else { String::new() };
                Kind::Login { reason, user }
            }
        };
        let kind = if self.counts.len() >= MOST_KINDS && !self.counts.contains_key(&kind) {
            Kind::Other
        } else {
            kind
        };
        let (count, told) = self.counts.entry(kind.clone()).or_default();
        *count += 1;
        let (n, due) = (*count, told.due(*count));
        (kind, n, due, told_login)
    }
}

/// The layer, with the filter that feeds it zenoh's two targets and nothing else.
pub fn layer<S>() -> impl Layer<S>
where
    S: Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
{
    let targets = Targets::new()
        .with_target(ACL_TARGET, tracing::Level::TRACE)
        .with_target(LOGIN_TARGET, tracing::Level::DEBUG);
    Refusals.with_filter(targets)
}

struct Refusals;

/// The `message` field of an event.
#[derive(Default)]
struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

/// A refusal read from one of zenoh's lines.
#[derive(Debug, PartialEq)]
enum Refusal {
    /// `zid` (with its ACL subject, when zenoh named it) may not `action` on `key`.
    Message { zid: String, subject: Option<String>, action: String, key: String },
    /// A session's login failed, for `reason`: the login of `user` (as zenoh quotes it), from
    /// `from` (the remote locator), each when zenoh's message names it.
    Login { reason: String, user: Option<String>, from: Option<String> },
}

/// Whether a login refused for `reason` was of a user the router knows (a wrong password; an
/// unknown user's name is the network's to choose).
fn known_user(reason: &str) -> bool {
    reason.contains("Invalid password")
}

/// Reads zenoh's `"{zid} on {subject} is unauthorized to {action} on {key}"` and its cached
/// form `"Using cached result: {zid} is unauthorized to {action} on {key}"`, and a failed login's
/// `"Refused a link from {locator}: … Invalid user \"{name}\"."` / `"… Invalid password for user
/// \"{name}\"."` (our zenoh-transport; the published one says `"… Invalid user."` /
/// `"… Invalid password."` alone, read too).
fn parse(target: &str, message: &str) -> Option<Refusal> {
    if target.starts_with(ACL_TARGET) {
        let (who, what) = message.split_once(" is unauthorized to ")?;
        let who = who.strip_prefix("Using cached result: ").unwrap_or(who);
        let (zid, subject) = match who.split_once(" on ") {
            Some((zid, subject)) => (zid, Some(subject.to_owned())),
            None => (who, None),
        };
        let (action, key) = what.rsplit_once(" on ")?;
        return Some(Refusal::Message {
            zid: zid.to_owned(),
            subject,
            action: action.to_owned(),
            key: key.to_owned(),
        });
    }
    if target.starts_with(LOGIN_TARGET)
        && (message.contains("Invalid user") || message.contains("Invalid password"))
    {
        let (from, error) = match message.strip_prefix("Refused a link from ") {
            Some(rest) => match rest.split_once(": ") {
                Some((from, error)) => (Some(from.to_owned()), error),
                None => (None, message),
            },
            None => (None, message),
        };
        // zenoh's error ends with the source file and line it was raised at (an absolute path
        // for a registry crate, a relative one for a patched copy): not the operator's.
        let error = match error.rfind(" at ") {
            Some(at) if error[at..].contains(".rs:") => &error[..at],
            _ => error,
        };
        let error = error.trim_end_matches('.');
        let (reason, user) = match error.split_once(" for user ").or_else(|| {
            error.find("Invalid user ").map(|at| error.split_at(at + "Invalid user".len()))
        }) {
            Some((reason, user)) => (reason.trim_end(), Some(user.trim().to_owned())),
            None => (error, None),
        };
        return Some(Refusal::Login { reason: format!("{reason}."), user, from });
    }
    None
}

impl<S: Subscriber> Layer<S> for Refusals {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let mut message = Message::default();
        event.record(&mut message);
        let Some(refusal) = parse(event.metadata().target(), &message.0) else { return };
        let mut book = BOOK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let (kind, n, due, told_login) = book.count(refusal);
        drop(book);
        match kind {
            _ if !due => {}
            Kind::Message { .. } | Kind::Other => {
                tracing::warn!(target: "slidewire::router", "refused: {kind} ({n} refused so far)")
            }
            Kind::Login { reason, .. } => {
                let who = told_login.unwrap_or_default();
                tracing::warn!(target: "slidewire::router", "refused a login of {who}: {reason} ({n} so far)")
            }
        }
    }
}

/// Logs every kind of refusal seen, with its total (the router calls it when it stops).
pub fn log_summary() {
    let book = BOOK.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for (kind, (count, _)) in &book.counts {
        tracing::warn!(target: "slidewire::router", "refused in all: {count} × {kind}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A client refused on ever new keys from ever new sessions fills the book to its bound,
    /// and then every refusal is still counted, under "other".
    #[test]
    fn the_book_of_refusals_is_bounded_and_still_counts_everything() {
        let mut book = Book::new();
        let refusal = |i: usize| Refusal::Message {
            zid: format!("{i:x}"),
            subject: Some("username=dashboard".into()),
            action: "Put (ingress)".into(),
            key: format!("slidewire/arm1/x{i}"),
        };
        let n = MOST_KINDS + 1000;
        for i in 0..n {
            book.count(refusal(i));
        }
        assert_eq!(book.counts.len(), MOST_KINDS + 1);
        assert_eq!(book.subjects.len(), MOST_SUBJECTS);
        assert_eq!(book.counts.values().map(|(c, _)| c).sum::<u64>(), n as u64);
        assert_eq!(book.counts[&Kind::Other].0, 1000);
        // A kind already in the book is still counted apart.
        let (kind, count, _, _) = book.count(refusal(0));
        assert!(matches!(kind, Kind::Message { .. }) && count == 2, "{kind} {count}");
        // Others are told as any kind is (the first, then every 1000th), saying what they are.
        let (kind, count, due, _) = book.count(refusal(n));
        assert_eq!((kind.clone(), count, due), (Kind::Other, 1001, true));
        assert!(kind.to_string().contains("more than 4096 kinds"), "{kind}");
    }

    #[test]
    fn zenohs_refusals_are_read_with_who_what_and_key() {
        let first = parse(
            "zenoh::net::routing::interceptor::access_control",
            "a1b2 on username=dashboard is unauthorized to Put (ingress) on slidewire/arm1/cmd",
        );
        assert_eq!(
            first,
            Some(Refusal::Message {
                zid: "a1b2".into(),
                subject: Some("username=dashboard".into()),
                action: "Put (ingress)".into(),
                key: "slidewire/arm1/cmd".into(),
            })
        );
        let cached = parse(
            "zenoh::net::routing::interceptor::access_control",
            "Using cached result: a1b2 is unauthorized to Put (ingress) on slidewire/arm1/cmd",
        );
        assert!(matches!(cached, Some(Refusal::Message { subject: None, .. })), "{cached:?}");
        // Allowed messages, other targets and other lines are not refusals.
        let allowed = "a1b2 on x is authorized to Put (ingress) on slidewire/arm1/cmd";
        assert_eq!(parse(ACL_TARGET, allowed), None);
        assert_eq!(parse("other", "a is unauthorized to b on c"), None);
        // The published zenoh-transport's line: no user, no address.
        let login = parse(
            "zenoh_transport::unicast::establishment::accept",
            "UsrPwd extension - Recv OpenSyn. Invalid password. at /root/.cargo/x/usrpwd.rs:424.",
        );
        let reason = "UsrPwd extension - Recv OpenSyn. Invalid password.".to_owned();
        assert_eq!(login, Some(Refusal::Login { reason: reason.clone(), user: None, from: None }));
        assert!(known_user(&reason));
        // Ours (third_party/zenoh-transport): the address and the user.
        let login = parse(
            "zenoh_transport::unicast::establishment::accept",
            "Refused a link from tls/10.0.0.7:50122: UsrPwd extension - Recv OpenSyn. Invalid \
             password for user \"dashboard\". at third_party/x/usrpwd.rs:430.",
        );
        let expected = Refusal::Login {
            reason,
            user: Some("\"dashboard\"".into()),
            from: Some("tls/10.0.0.7:50122".into()),
        };
        assert_eq!(login, Some(expected));
        let unknown = parse(
            "zenoh_transport::unicast::establishment::accept",
            "Refused a link from tcp/[::1]:4000: UsrPwd extension - Recv OpenSyn. Invalid user \
             \"mallory\\n\". at /x/usrpwd.rs:420.",
        );
        let expected = Refusal::Login {
            reason: "UsrPwd extension - Recv OpenSyn. Invalid user.".into(),
            user: Some("\"mallory\\n\"".into()),
            from: Some("tcp/[::1]:4000".into()),
        };
        assert_eq!(unknown, Some(expected));
        assert!(!known_user("UsrPwd extension - Recv OpenSyn. Invalid user."));
    }
}
