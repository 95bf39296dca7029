//! `slidewire secure init`: everything a secure deployment needs, written outside the
//! repository with private file modes, so that nobody edits tracked files to hold secrets.
//!
//! For robots `R1, R2, …` it writes into one new directory:
//!
//! | file | what |
//! |---|---|
//! | `ca.crt`, `ca.key` | a private CA (keep `ca.key` offline once the deployment is made) |
//! | `router.crt`, `router.key`, `router.json5` | the router: TLS with mutual TLS, the password file, per-robot access control |
//! | `credentials.txt` | `user:password` of every login (random passwords), read by the router |
//! | `<R>/plant.json5`, `<R>/plant.crt`, `<R>/plant.key` | robot R's plant: its login (user and certificate CN `<R>-plant`) |
//! | `<R>/controller.json5`, `<R>/controller.crt`, `<R>/controller.key` | robot R's controllers (`<R>-controller`) |
//! | `<R>/auth.key` | robot R's authentication key (`--auth-key`): only its plant and controllers hold it |
//! | `dashboard.json5`, `dashboard.crt`, `dashboard.key` | the dashboard (read-only, every robot) |
//!
//! The router's ACL gives each robot's plant and controller their own robot's keys only (robot
//! A's plant login cannot publish robot B's states), and binds every login to its certificate:
//! a subject matches only the username **and** the certificate CN of one role, so a stolen
//! password alone (or a certificate alone) gets nothing. Secrets are created with mode 0600 in
//! directories of mode 0700, and nothing existing is ever overwritten.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, ensure};
use rcgen::{
    BasicConstraints, CertificateParams, CertifiedIssuer, DnType, ExtendedKeyUsagePurpose, IsCa,
    KeyPair, KeyUsagePurpose, SanType,
};
use serde_json::{Value, json};
use slidewire_protocol::{AuthKey, keys};

/// What `slidewire secure init` is asked to make.
#[derive(Clone, Debug)]
pub struct InitOptions {
    /// Robot ids.
    pub robots: Vec<String>,
    /// The new directory.
    pub out: PathBuf,
    /// The router's listen endpoint, `tls/HOST:PORT` (what every client dials).
    pub listen: String,
    /// More names (IP addresses or DNS names) of the router for its certificate.
    pub names: Vec<String>,
    /// Key prefix.
    pub prefix: String,
}

/// The roles of one robot, and their login names.
fn login(robot: &str, role: &str) -> String {
    format!("{robot}-{role}")
}

/// A file only its owner may read, created (never overwritten).
fn write_private(path: &Path, text: &str) -> anyhow::Result<()> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        options.mode(0o600);
    }
    let mut file =
        options.open(path).with_context(|| format!("cannot create {}", path.display()))?;
    file.write_all(text.as_bytes()).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// A file anyone may read (a certificate), created (never overwritten).
fn write_public(path: &Path, text: &str) -> anyhow::Result<()> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    file.write_all(text.as_bytes()).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

fn private_dir(path: &Path) -> anyhow::Result<()> {
    let mut builder = std::fs::DirBuilder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::DirBuilderExt as _;
        builder.mode(0o700);
    }
    builder.create(path).map_err(|e| {
        let why = match e.kind() {
            std::io::ErrorKind::AlreadyExists => {
                "it exists: nothing is overwritten, give a new one"
            }
            std::io::ErrorKind::NotFound => "its parent directory does not exist: create it first",
            _ => "check the path and its permissions",
        };
        anyhow::anyhow!("cannot create {} ({why}): {e}", path.display())
    })
}

/// 24 random hexadecimal digits (96 bits).
fn password() -> anyhow::Result<String> {
    let mut bytes = [0u8; 12];
    getrandom::fill(&mut bytes).map_err(|e| anyhow::anyhow!("no random source: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The host of a `tls/HOST:PORT` endpoint (brackets of an IPv6 address removed).
fn endpoint_host(endpoint: &str) -> anyhow::Result<String> {
    let rest = endpoint.strip_prefix("tls/").with_context(|| {
        format!("--listen {endpoint}: the router listens on TLS only (tls/HOST:PORT)")
    })?;
    let (host, port) =
        rest.rsplit_once(':').with_context(|| format!("--listen {endpoint}: no port"))?;
    ensure!(port.parse::<u16>().is_ok(), "--listen {endpoint}: `{port}` is not a port");
    Ok(host.trim_start_matches('[').trim_end_matches(']').to_owned())
}

fn san(name: &str) -> anyhow::Result<SanType> {
    Ok(match name.parse::<std::net::IpAddr>() {
        Ok(ip) => SanType::IpAddress(ip),
        Err(_) => SanType::DnsName(
            name.to_owned().try_into().with_context(|| format!("`{name}` is no DNS name"))?,
        ),
    })
}

/// The CA and a leaf signer.
struct Ca {
    issuer: CertifiedIssuer<'static, KeyPair>,
}

impl Ca {
    fn new() -> anyhow::Result<Self> {
        let mut params = CertificateParams::new(Vec::<String>::new())?;
        params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        params.distinguished_name.push(DnType::CommonName, "slidewire deployment CA");
        params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        Ok(Self { issuer: CertifiedIssuer::self_signed(params, KeyPair::generate()?)? })
    }

    /// Writes `<base>.crt` and `<base>.key`: a certificate with common name `cn`.
    fn leaf(
        &self,
        base: &Path,
        cn: &str,
        sans: &[SanType],
        purpose: ExtendedKeyUsagePurpose,
    ) -> anyhow::Result<()> {
        let key = KeyPair::generate()?;
        let mut params = CertificateParams::new(Vec::<String>::new())?;
        params.subject_alt_names = sans.to_vec();
        // zenoh's mTLS subjects match on the CN (and zenoh #2400 wants one in every certificate).
        params.distinguished_name.push(DnType::CommonName, cn);
        params.extended_key_usages = vec![purpose];
        params.key_usages =
            vec![KeyUsagePurpose::DigitalSignature, KeyUsagePurpose::KeyEncipherment];
        let cert = params.signed_by(&key, &self.issuer)?;
        write_public(&base.with_extension("crt"), &cert.pem())?;
        write_private(&base.with_extension("key"), &key.serialize_pem())
    }
}

/// The send queues of every agent and the router: 16 batches per priority (a 1 kHz stream
/// survives a sending thread paused for a few milliseconds).
fn tx_queues() -> Value {
    json!({"queue": {"size": {
        "control": 16, "real_time": 16, "interactive_high": 16, "interactive_low": 16,
        "data_high": 16, "data": 16, "data_low": 16, "background": 16,
    }}})
}

/// A client's configuration: TLS with its certificate to the router, its login.
fn client_config(opts: &InitOptions, dir: &Path, cert: &Path, user: &str, pass: &str) -> Value {
    let path = |p: &Path| p.display().to_string();
    json!({
        "mode": "client",
        "connect": {
            "endpoints": [opts.listen],
            "timeout_ms": 10000,
            "retry": {"period_init_ms": 500, "period_max_ms": 2000, "period_increase_factor": 2},
        },
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
        "transport": {
            "link": {
                "protocols": ["tls"],
                "tx": tx_queues(),
                "tls": {
                    "root_ca_certificate": path(&dir.join("ca.crt")),
                    "verify_name_on_connect": true,
                    "enable_mtls": true,
                    "connect_private_key": path(&cert.with_extension("key")),
                    "connect_certificate": path(&cert.with_extension("crt")),
                },
            },
            "auth": {"usrpwd": {"user": user, "password": pass}},
        },
    })
}

fn rule(id: &str, flow: &str, messages: &[&str], key_exprs: Vec<String>) -> Value {
    json!({"id": id, "permission": "allow", "flows": [flow], "messages": messages,
        "key_exprs": key_exprs})
}

/// The router's access control: per robot and role, its own keys only.
fn access_control(opts: &InitOptions) -> Value {
    let p = &opts.prefix;
    let mut rules = Vec::new();
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    let subject = |name: &str| json!({"id": name, "usernames": [name], "cert_common_names": [name], "link_protocols": ["tls"]});
    for r in &opts.robots {
        let k = |suffix: &str| format!("{p}/{r}/{suffix}");
        let (plant, controller) = (login(r, "plant"), login(r, "controller"));
        let id = |who: &str, what: &str| format!("{who}-{what}");
        let plant_rules = vec![
            rule(
                &id(&plant, "publish"),
                "ingress",
                &["put"],
                vec![k("state"), k("telemetry/plant")],
            ),
            rule(&id(&plant, "subscribe"), "ingress", &["declare_subscriber"], vec![k("cmd")]),
            rule(&id(&plant, "receive"), "egress", &["put"], vec![k("cmd")]),
            rule(
                &id(&plant, "serve-info"),
                "ingress",
                &["declare_queryable", "reply"],
                vec![k("info/plant")],
            ),
            rule(&id(&plant, "info-queries"), "egress", &["query"], vec![k("info/*")]),
            rule(&id(&plant, "token"), "ingress", &["liveliness_token"], vec![k("alive/plant")]),
        ];
        // A standby follows the active controller's telemetry (its warm start).
        let controller_rules = vec![
            rule(
                &id(&controller, "publish"),
                "ingress",
                &["put"],
                vec![k("cmd"), k("telemetry/controller")],
            ),
            rule(
                &id(&controller, "subscribe"),
                "ingress",
                &["declare_subscriber"],
                vec![k("state"), k("telemetry/controller")],
            ),
            rule(
                &id(&controller, "receive"),
                "egress",
                &["put"],
                vec![k("state"), k("telemetry/controller")],
            ),
            rule(
                &id(&controller, "serve-info"),
                "ingress",
                &["declare_queryable", "reply"],
                vec![k("info/controller")],
            ),
            rule(&id(&controller, "info-queries"), "egress", &["query"], vec![k("info/*")]),
            rule(
                &id(&controller, "token"),
                "ingress",
                &["liveliness_token"],
                vec![k("alive/controller/*")],
            ),
        ];
        for (who, list) in [(plant, plant_rules), (controller, controller_rules)] {
            let ids: Vec<Value> = list.iter().map(|r| r["id"].clone()).collect();
            rules.extend(list);
            subjects.push(subject(&who));
            policies.push(json!({"id": format!("{who}-policy"), "subjects": [who], "rules": ids}));
        }
    }
    let all = |suffix: &str| format!("{p}/*/{suffix}");
    let dashboard_rules = vec![
        rule("dashboard-subscribe", "ingress", &["declare_subscriber"], vec![format!("{p}/*/**")]),
        rule(
            "dashboard-receive",
            "egress",
            &["put"],
            vec![all("state"), all("cmd"), all("telemetry/plant"), all("telemetry/controller")],
        ),
        rule(
            "dashboard-token",
            "ingress",
            &["liveliness_token"],
            vec![keys::dashboard_alive(p, "*")],
        ),
    ];
    let ids: Vec<Value> = dashboard_rules.iter().map(|r| r["id"].clone()).collect();
    rules.extend(dashboard_rules);
    subjects.push(subject("dashboard"));
    policies.push(json!({"id": "dashboard-policy", "subjects": ["dashboard"], "rules": ids}));
    // What every agent does: ask for run descriptions, follow liveliness, learn subscribers.
    let common = vec![
        rule("agents-query-info", "ingress", &["query"], vec![all("info/*")]),
        rule("agents-receive-info", "egress", &["reply", "declare_queryable"], vec![all("info/*")]),
        rule(
            "agents-watch-liveliness",
            "ingress",
            &["declare_liveliness_subscriber", "liveliness_query"],
            vec![format!("{p}/**")],
        ),
        rule("agents-see-tokens", "egress", &["liveliness_token"], vec![format!("{p}/**")]),
        rule("agents-see-subscribers", "egress", &["declare_subscriber"], vec![format!("{p}/**")]),
    ];
    let ids: Vec<Value> = common.iter().map(|r| r["id"].clone()).collect();
    rules.extend(common);
    // Every login, each bound to its own certificate: one subject per role (a subject with
    // several usernames and CNs would match any pairing of them).
    let everyone: Vec<String> =
        subjects.iter().filter_map(|s| s["id"].as_str().map(str::to_owned)).collect();
    policies.push(json!({"id": "agents-policy", "subjects": everyone, "rules": ids}));
    json!({"enabled": true, "default_permission": "deny", "rules": rules, "subjects": subjects,
        "policies": policies})
}

fn router_config(opts: &InitOptions, dir: &Path) -> Value {
    let path = |name: &str| dir.join(name).display().to_string();
    json!({
        "mode": "router",
        "listen": {"endpoints": [opts.listen]},
        "connect": {"endpoints": []},
        "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
        "adminspace": {"permissions": {"read": false, "write": false}},
        "transport": {
            "link": {
                "protocols": ["tls"],
                "tx": tx_queues(),
                "tls": {
                    "listen_private_key": path("router.key"),
                    "listen_certificate": path("router.crt"),
                    "root_ca_certificate": path("ca.crt"),
                    "enable_mtls": true,
                },
            },
            "auth": {"usrpwd": {"dictionary_file": path("credentials.txt")}},
        },
        "access_control": access_control(opts),
    })
}

fn json5(header: &str, value: &Value) -> anyhow::Result<String> {
    let body = serde_json::to_string_pretty(value)?;
    let comments: String = header.lines().map(|l| format!("// {l}\n")).collect();
    Ok(format!("{comments}{body}\n"))
}

/// Writes the deployment; returns the directory (absolute).
pub fn init(opts: &InitOptions) -> anyhow::Result<PathBuf> {
    ensure!(!opts.robots.is_empty(), "--robots: name at least one robot (e.g. --robots arm1,arm2)");
    keys::validate_prefix(&opts.prefix)?;
    let mut seen = std::collections::BTreeSet::new();
    for r in &opts.robots {
        keys::validate_robot(r)?;
        ensure!(seen.insert(r), "--robots: `{r}` is listed twice");
        ensure!(
            r != "dashboard",
            "--robots: `dashboard` is the dashboard's login; name the robot otherwise"
        );
    }
    let host = endpoint_host(&opts.listen)?;
    private_dir(&opts.out)?;
    let dir = opts.out.canonicalize()?;
    let ca = Ca::new()?;
    write_public(&dir.join("ca.crt"), &ca.issuer.pem())?;
    write_private(&dir.join("ca.key"), &ca.issuer.key().serialize_pem())?;
    let mut names = vec![host];
    names.extend(opts.names.iter().cloned());
    if names.iter().all(|n| n != "localhost") && names.iter().any(|n| n == "127.0.0.1") {
        names.push("localhost".into());
    }
    let sans = names.iter().map(|n| san(n)).collect::<anyhow::Result<Vec<_>>>()?;
    ca.leaf(&dir.join("router"), "router", &sans, ExtendedKeyUsagePurpose::ServerAuth)?;
    let mut credentials = String::new();
    let mut client = |cert: &Path, user: &str, file: &Path, about: &str| -> anyhow::Result<()> {
        ca.leaf(cert, user, &[], ExtendedKeyUsagePurpose::ClientAuth)?;
        let pass = password()?;
        credentials.push_str(&format!("{user}:{pass}\n"));
        let header = format!(
            "slidewire: {about}, written by `slidewire secure init`.\nIts login `{user}` (password and certificate) is its own: keep this file private.\nUse: --zenoh-config {}",
            file.display()
        );
        write_private(file, &json5(&header, &client_config(opts, &dir, cert, user, &pass))?)
    };
    for r in &opts.robots {
        let rd = dir.join(r);
        private_dir(&rd)?;
        for role in ["plant", "controller"] {
            let user = login(r, role);
            client(
                &rd.join(role),
                &user,
                &rd.join(format!("{role}.json5")),
                &format!("the {role} of robot {r}"),
            )?;
        }
        AuthKey::generate()?.save(
            &rd.join("auth.key"),
            &format!("robot {r}'s authentication key (--auth-key): only its plant and controllers hold it"),
        )?;
    }
    client(&dir.join("dashboard"), "dashboard", &dir.join("dashboard.json5"), "the dashboard")?;
    write_private(&dir.join("credentials.txt"), &credentials)?;
    let header = format!(
        "slidewire: the router of robots {}, written by `slidewire secure init`.\nTLS with mutual TLS, a login per robot and role, access control per robot.\nUse: slidewire router --zenoh-config {}",
        opts.robots.join(", "),
        dir.join("router.json5").display()
    );
    write_private(&dir.join("router.json5"), &json5(&header, &router_config(opts, &dir))?)?;
    Ok(dir)
}

/// What to run, for the user (printed after [`init`]).
pub fn next_steps(opts: &InitOptions, dir: &Path) -> String {
    let mut out =
        format!("wrote a deployment for {} into {}\n", opts.robots.join(", "), dir.display());
    out += &format!("  slidewire router --zenoh-config {}\n", dir.join("router.json5").display());
    for r in &opts.robots {
        let rd = dir.join(r);
        let auth = rd.join("auth.key");
        out += &format!(
            "  slidewire plant --robot {r} --zenoh-config {} --auth-key {} ...\n",
            rd.join("plant.json5").display(),
            auth.display()
        );
        out += &format!(
            "  slidewire controller --robot {r} --zenoh-config {} --auth-key {} ...\n",
            rd.join("controller.json5").display(),
            auth.display()
        );
    }
    out += &format!(
        "  slidewire dashboard --zenoh-config {} ...\n",
        dir.join("dashboard.json5").display()
    );
    out += "Copy each agent's files to its host only; keep ca.key offline.\n";
    out
}
