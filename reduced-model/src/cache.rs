//! The design a rig runs: the built-in one for the built-in rig, else a cached design of the rig's fingerprint,
//! else a fresh one (stored in the cache). Above both `design` and `builtin`, which it chooses between.

use std::path::{Path, PathBuf};

use rotor::spec::RotorSpec;

use crate::design::{design, fingerprint, Design, DesignError, DesignSettings, JSON_FILE};

/// Where designs are cached, one directory per fingerprint: `$MRSFD_DESIGN_CACHE`, else `target/designs` of this
/// workspace.
pub fn cache_dir() -> PathBuf {
    std::env::var_os("MRSFD_DESIGN_CACHE")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/designs"))
}

/// The built-in design when `spec` is the built-in rig (no design work), else the cached design of its
/// fingerprint, else a fresh design (stored in the cache). `note` hears what happened (for a progress line).
pub fn for_rig(spec: &RotorSpec, note: &mut dyn FnMut(&str)) -> Result<Design, DesignError> {
    let settings = DesignSettings::default();
    let fp = fingerprint(spec, &settings);
    if let Some(d) = crate::builtin::design_if(spec, fp)? {
        return Ok(d);
    }
    let dir = cache_dir().join(fp.hex());
    if dir.join(JSON_FILE).is_file() {
        if let Ok(d) = Design::load_for(&dir, spec, &settings) {
            note(&format!("design {fp}: cached in {}", dir.display()));
            return Ok(d);
        }
    }
    note(&format!("design {fp}: designing this rig (reduced model, observer, TS damper model) ..."));
    let t0 = std::time::Instant::now();
    let d = design(spec, &settings)?.design;
    // a cache that cannot be written costs a redesign next time, nothing else
    if d.write(spec, &dir).is_err() {
        note(&format!("design {fp}: could not store it in {}", dir.display()));
    }
    note(&format!("design {fp}: {} states, done in {:.1} s", d.summary.states, t0.elapsed().as_secs_f64()));
    Ok(d)
}
