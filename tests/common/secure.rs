//! The secure deployment's test material: certificates made at test time (rcgen; no private
//! key is committed) and the shipped `config/secure/` files pointed at them.

use std::path::Path;

use rcgen::{
    BasicConstraints, CertificateParams, CertifiedIssuer, DnType, ExtendedKeyUsagePurpose, IsCa,
    KeyPair, KeyUsagePurpose, SanType,
};

/// A CA and certificates signed by it, written as PEM files into `dir/certs`; the router's
/// names `router_ip` (what the clients dial and check).
pub fn write_certificates(dir: &Path, mtls_clients: &[&str], router_ip: &str) {
    let certs = dir.join("certs");
    std::fs::create_dir_all(&certs).unwrap();
    let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name.push(DnType::CommonName, "slidewire test CA");
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    let ca = CertifiedIssuer::self_signed(ca, KeyPair::generate().unwrap()).unwrap();
    std::fs::write(certs.join("ca.crt"), ca.pem()).unwrap();
    let leaf = |name: &str, purpose: ExtendedKeyUsagePurpose| {
        let key = KeyPair::generate().unwrap();
        let mut p = CertificateParams::new(vec!["localhost".to_owned()]).unwrap();
        p.subject_alt_names.push(SanType::IpAddress(router_ip.parse().unwrap()));
        // A CN in every certificate (zenoh #2400; and mTLS subjects match on it).
        p.distinguished_name.push(DnType::CommonName, name);
        p.extended_key_usages = vec![purpose];
        let cert = p.signed_by(&key, &ca).unwrap();
        std::fs::write(certs.join(format!("{name}.crt")), cert.pem()).unwrap();
        std::fs::write(certs.join(format!("{name}.key")), key.serialize_pem()).unwrap();
    };
    leaf("router", ExtendedKeyUsagePurpose::ServerAuth);
    for client in mtls_clients {
        leaf(client, ExtendedKeyUsagePurpose::ClientAuth);
    }
}

/// A shipped file of `config/secure/`, its paths pointed into `dir`.
pub fn secure_config(dir: &Path, name: &str, password: Option<&str>, mtls: bool) -> String {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/secure");
    let mut text = std::fs::read_to_string(shipped.join(format!("{name}.json5"))).unwrap();
    let certs = format!("{}/", dir.join("certs").display());
    text = text.replace("config/secure/certs/", &certs).replace(
        "config/secure/credentials.txt",
        &dir.join("credentials.txt").display().to_string(),
    );
    if let Some(p) = password {
        text = text.replace(&format!("CHANGE-ME-{name}-password"), p);
        assert!(text.contains(p), "{name}.json5 has no password placeholder");
    }
    if mtls && name != "router" {
        text = text
            .replace("enable_mtls: false", "enable_mtls: true")
            .replace(
                &format!("// connect_private_key: \"{certs}"),
                &format!("connect_private_key: \"{certs}"),
            )
            .replace(
                &format!("// connect_certificate: \"{certs}"),
                &format!("connect_certificate: \"{certs}"),
            );
    }
    text
}
