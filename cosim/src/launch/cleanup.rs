//! Clean-up of a domain's transport files: what iceoryx2 keeps under
//! `/dev/shm` and its root folder for a domain after its last process left
//! (and the Unix-socket folder of the `uds` transport). Data path: the
//! domain name → the files of its prefix → removed.

use shared_types::services::DOMAIN_PREFIX;

/// Remove what iceoryx2 keeps of a domain after its last process left.
pub fn cleanup_domain(domain: &str) {
    let prefix = format!("{DOMAIN_PREFIX}{domain}_");
    let root = shared_types::services::iceoryx2_root();
    for dir in ["/dev/shm", root.as_str()] {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(std::env::temp_dir().join(format!("cosim-uds-{domain}")));
}
