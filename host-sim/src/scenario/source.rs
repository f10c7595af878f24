//! Where a scenario comes from: the built-in paper scenarios, TOML text and files (merged over
//! the defaults, unknown keys refused with their dotted name), and `KEY=VALUE` overrides.

use super::{Scenario, ScenarioError};

/// The GT counts and area sides of the built-in paper scenarios.
pub const BUILTIN_K: [usize; 2] = [20, 40];
/// Area sides of the built-in paper scenarios, m.
pub const BUILTIN_AREA: [u32; 4] = [500, 1000, 1500, 2000];

/// Deep-merges `over` into `base`: tables merge key by key, anything else replaces; an
/// integer replacing a float stays a float (`area_m = 1500` means 1500.0).
fn merge(base: &mut toml::Value, over: toml::Value) {
    match over {
        toml::Value::Table(o) if base.is_table() => {
            if let toml::Value::Table(b) = base {
                for (k, v) in o {
                    match b.get_mut(&k) {
                        Some(slot) => merge(slot, v),
                        None => {
                            b.insert(k, v);
                        }
                    }
                }
            }
        }
        toml::Value::Integer(n) if base.is_float() => *base = toml::Value::Float(n as f64),
        o => *base = o,
    }
}

/// The dotted key of the TOML line containing byte `pos` (`[table]` prefix included).
fn key_at(text: &str, pos: usize) -> String {
    let upto = &text[..pos.min(text.len())];
    let line_start = upto.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let key = line.split('=').next().unwrap_or("").trim();
    let table = upto[..line_start].lines().rev().find_map(|l| {
        l.trim()
            .strip_prefix('[')
            .and_then(|l| l.strip_suffix(']'))
            .map(str::trim)
    });
    match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    }
}

/// Short aliases accepted by [`Scenario::set`] for the sweep variables of SPEC §7.
const ALIASES: [(&str, &str); 9] = [
    ("U", "num_uavs"),
    ("K", "num_gts"),
    ("d", "area_m"),
    ("W", "bandwidth_hz"),
    ("rho_oh", "overhead_rho"),
    ("rho_lambda", "burstiness"),
    ("T", "slots"),
    ("sigma_gnss", "faults.gnss_sigma_m"),
    ("p_report", "faults.report_p"),
];

impl Scenario {
    /// Names of the built-in scenarios, `paper-k{K}-a{d}`.
    pub fn builtin_names() -> Vec<String> {
        let mut v = Vec::new();
        for k in BUILTIN_K {
            for a in BUILTIN_AREA {
                v.push(format!("paper-k{k}-a{a}"));
            }
        }
        v
    }

    /// A built-in paper scenario by name, e.g. `paper-k20-a1000`.
    pub fn builtin(name: &str) -> Option<Scenario> {
        let rest = name.strip_prefix("paper-k")?;
        let (k, a) = rest.split_once("-a")?;
        let k: usize = k.parse().ok()?;
        let a: u32 = a.parse().ok()?;
        if !BUILTIN_K.contains(&k) || !BUILTIN_AREA.contains(&a) {
            return None;
        }
        Some(Scenario {
            name: name.into(),
            num_gts: k,
            area_m: f64::from(a),
            ..Scenario::default()
        })
    }

    /// Parses a TOML scenario (unknown keys are an error; missing keys take defaults, also
    /// inside the per-type tables such as `[people]`).
    pub fn from_toml(text: &str) -> Result<Scenario, ScenarioError> {
        let user: toml::Table = toml::from_str(text)
            .map_err(|e| ScenarioError::new("toml", e.message().replace('\n', " ")))?;
        let mut root = toml::Value::try_from(Scenario::default())
            .map_err(|e| ScenarioError::new("toml", e.to_string()))?;
        merge(&mut root, toml::Value::Table(user));
        root.try_into().map_err(|e: toml::de::Error| {
            let msg = e.message().replace('\n', " ");
            // Unknown keys are named in the message; for type errors, parsing the text alone
            // yields a span, whose line names the key.
            let field = msg
                .strip_prefix("unknown field `")
                .and_then(|m| m.split('`').next())
                .map(str::to_string)
                .or_else(|| {
                    toml::from_str::<Scenario>(text)
                        .err()
                        .and_then(|d| d.span())
                        .map(|sp| key_at(text, sp.start))
                })
                .unwrap_or_else(|| "toml".to_string());
            ScenarioError::new(field, msg)
        })
    }

    /// A built-in name or a TOML file path.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if let Some(s) = Scenario::builtin(name_or_path) {
            return Ok(s);
        }
        let text = std::fs::read_to_string(name_or_path).map_err(|e| {
            ScenarioError::new(
                name_or_path,
                format!(
                    "not a built-in scenario ({}) and not a readable file: {e}",
                    Scenario::builtin_names().join(", ")
                ),
            )
        })?;
        let mut s = Scenario::from_toml(&text).map_err(|e| ScenarioError {
            field: e.field,
            reason: format!("{} (in {name_or_path})", e.reason),
        })?;
        if s.name == Scenario::default().name {
            s.name = name_or_path.to_string();
        }
        Ok(s)
    }

    /// Applies one `key=value` override; `key` may be dotted (`people.lambda_high`) or one of
    /// the aliases U, K, d, W, rho_oh, rho_lambda, T. The value is read as TOML (a number,
    /// a boolean, a quoted string, an array), or else as a bare string.
    pub fn set(&mut self, assignment: &str) -> Result<(), ScenarioError> {
        let (key, value) = assignment
            .split_once('=')
            .ok_or_else(|| ScenarioError::new(assignment, "expected KEY=VALUE"))?;
        let key = key.trim();
        let key = ALIASES
            .iter()
            .find(|(a, _)| *a == key)
            .map_or(key, |(_, f)| *f);
        let new: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", value.trim()))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.trim().to_string()));
        let parsed = self.with_value(key, new.clone()).or_else(|e| match new {
            // An integer given for a float field that has no value yet (an unset option).
            toml::Value::Integer(n) => self.with_value(key, toml::Value::Float(n as f64)),
            _ => Err(e),
        })?;
        *self = parsed;
        Ok(())
    }

    fn with_value(&self, key: &str, mut new: toml::Value) -> Result<Scenario, ScenarioError> {
        let mut root =
            toml::Value::try_from(self).map_err(|e| ScenarioError::new(key, e.to_string()))?;
        // `faults` is left out while off; its fields can still be set.
        if let Some(t) = root.as_table_mut() {
            if !t.contains_key("faults") {
                let off = toml::Value::try_from(super::Faults::default())
                    .map_err(|e| ScenarioError::new(key, e.to_string()))?;
                t.insert("faults".into(), off);
            }
            // So is `monitor` while it is the default.
            if !t.contains_key("monitor") {
                let off = toml::Value::try_from(super::MonitorConfig::default())
                    .map_err(|e| ScenarioError::new(key, e.to_string()))?;
                t.insert("monitor".into(), off);
            }
        }
        let mut slot = &mut root;
        let parts: Vec<&str> = key.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let table = slot.as_table_mut().ok_or_else(|| {
                ScenarioError::new(key, format!("`{part}` is not inside a table"))
            })?;
            if i + 1 == parts.len() {
                if let (Some(toml::Value::Float(_)), toml::Value::Integer(n)) =
                    (table.get(*part), &new)
                {
                    new = toml::Value::Float(*n as f64);
                }
                table.insert((*part).to_string(), new);
                break;
            }
            slot = table
                .get_mut(*part)
                .ok_or_else(|| ScenarioError::new(key, "no such field"))?;
        }
        root.try_into()
            .map_err(|e: toml::de::Error| ScenarioError::new(key, e.message().replace('\n', " ")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traffic::GtType;

    #[test]
    fn builtins_parse_and_validate() {
        for n in Scenario::builtin_names() {
            let s = Scenario::builtin(&n).unwrap();
            s.validate().unwrap();
        }
        let s = Scenario::builtin("paper-k40-a1500").unwrap();
        assert_eq!((s.num_gts, s.area_m), (40, 1500.0));
        assert!(Scenario::builtin("paper-k30-a1000").is_none());
        assert_eq!(Scenario::default().minislots(), 200);
    }

    #[test]
    fn toml_round_trip_and_unknown_keys() {
        let s = Scenario::default();
        let text = toml::to_string(&s).unwrap();
        assert_eq!(Scenario::from_toml(&text).unwrap(), s);
        let e = Scenario::from_toml("num_gts = 30\nbandwith_hz = 1.0\n").unwrap_err();
        assert_eq!(e.field, "bandwith_hz");
        let partial = Scenario::from_toml("num_gts = 30\n[people]\nlambda_high = 2.0\n").unwrap();
        assert_eq!(partial.num_gts, 30);
        assert_eq!(partial.people.lambda_high, 2.0);
        assert_eq!(partial.people.lambda_low, 0.3);
        assert_eq!(
            Scenario::from_toml("area_m = 1500\n").unwrap().area_m,
            1500.0
        );
        let e = Scenario::from_toml("[people]\nlambda_low = \"x\"\n").unwrap_err();
        assert_eq!(e.field, "people.lambda_low");
        let e = Scenario::from_toml("num_gts = -3\n").unwrap_err();
        assert_eq!(e.field, "num_gts");
    }

    #[test]
    fn overrides() {
        let mut s = Scenario::default();
        s.set("W=2e6").unwrap();
        assert_eq!(s.bandwidth_hz, 2e6);
        s.set("area_m=1500").unwrap();
        assert_eq!(s.area_m, 1500.0);
        s.set("people.lambda_high=2").unwrap();
        assert_eq!(s.people.lambda_high, 2.0);
        s.set("rho_lambda=4").unwrap();
        assert_eq!(s.mmpp(GtType::Sensor).lambda_high, 4.0);
        s.set("rho_oh=0.05").unwrap();
        assert_eq!(s.overhead_rho, 0.05);
        assert!(s.set("nonsense=1").is_err());
        assert!(s.set("num_gts=abc").is_err());
        assert!(s.set("novalue").is_err());
    }
}
