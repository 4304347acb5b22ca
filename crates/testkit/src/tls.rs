//! A certificate authority for TLS tests (feature `tls`): certificates
//! and keys made for the test, for `localhost` and 127.0.0.1.

#![allow(clippy::unwrap_used)]

use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, KeyPair, SanType};
use std::path::{Path, PathBuf};

/// A certificate authority of a test's own, its certificate written as
/// `<dir>/<name>-ca.pem`, that signs identities for `localhost` and
/// 127.0.0.1.
#[allow(missing_debug_implementations)]
pub struct Authority {
    dir: PathBuf,
    name: String,
    certificate: rcgen::Certificate,
    key: KeyPair,
}

impl Authority {
    /// A new authority named `name`, its files in `dir`.
    ///
    /// # Panics
    ///
    /// When the files cannot be written.
    pub fn new(dir: &Path, name: &str) -> Self {
        let mut params = CertificateParams::new(Vec::<String>::new()).unwrap();
        params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        params
            .distinguished_name
            .push(DnType::CommonName, format!("phalanx test {name}"));
        let key = KeyPair::generate().unwrap();
        let certificate = params.self_signed(&key).unwrap();
        std::fs::write(dir.join(format!("{name}-ca.pem")), certificate.pem()).unwrap();
        Self {
            dir: dir.to_path_buf(),
            name: name.into(),
            certificate,
            key,
        }
    }

    pub fn ca(&self) -> PathBuf {
        self.dir.join(format!("{}-ca.pem", self.name))
    }

    /// A certificate and private key (mode 600) for `who`, signed by
    /// this authority: `<dir>/<name>-<who>.pem` and `.key`.
    ///
    /// # Panics
    ///
    /// When the files cannot be written.
    pub fn identity(&self, who: &str) -> (PathBuf, PathBuf) {
        let mut params = CertificateParams::new(vec!["localhost".to_string()]).unwrap();
        params
            .subject_alt_names
            .push(SanType::IpAddress([127, 0, 0, 1].into()));
        params.distinguished_name.push(DnType::CommonName, who);
        let key = KeyPair::generate().unwrap();
        let certificate = params
            .signed_by(&key, &self.certificate, &self.key)
            .unwrap();
        let (cert_path, key_path) = (
            self.dir.join(format!("{}-{who}.pem", self.name)),
            self.dir.join(format!("{}-{who}.key", self.name)),
        );
        std::fs::write(&cert_path, certificate.pem()).unwrap();
        crate::private_file(&key_path, &key.serialize_pem());
        (cert_path, key_path)
    }
}
