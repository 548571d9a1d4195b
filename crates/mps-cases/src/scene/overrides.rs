//! Reading a scene from TOML: the strict reader (unknown keys are errors,
//! with the nearest known key as a hint) and the `--set KEY=VALUE`
//! overrides applied to it.

use std::path::Path;

use mps_core::Method;

use super::{file_label, Scene, SceneError};

/// The TOML value of an override's right-hand side: a TOML value if it
/// parses as one, else (a bare word such as `koshizuka1996`) a string.
fn parse_value(text: &str) -> Result<toml::Value, String> {
    let text = text.trim();
    if text.is_empty() {
        return Err("empty value".into());
    }
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(mut t) => Ok(t.remove("v").expect("key v was just parsed")),
        Err(e) => {
            let bare = text
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/'));
            if bare {
                Ok(toml::Value::String(text.to_owned()))
            } else {
                Err(format!(
                    "value `{text}` is not a TOML value: {}",
                    e.message()
                ))
            }
        }
    }
}

/// `key` with every `[i]` written as the segment `.i`: `probes[2].times`,
/// the form error messages use, is `probes.2.times`.
fn bracket_indices_as_segments(key: &str) -> Result<String, String> {
    let unmatched = || format!("key `{key}` has an unmatched bracket");
    let (mut out, mut rest) = (String::with_capacity(key.len()), key);
    while let Some(open) = rest.find('[') {
        let (before, after) = (&rest[..open], &rest[open + 1..]);
        let close = after.find(']').ok_or_else(unmatched)?;
        if before.contains(']') || after[..close].contains('[') {
            return Err(unmatched());
        }
        out.push_str(before);
        out.push('.');
        out.push_str(&after[..close]);
        rest = &after[close + 1..];
    }
    if rest.contains(']') {
        return Err(unmatched());
    }
    out.push_str(rest);
    Ok(out)
}

/// Sets the dotted `key` in `table` to `value`, creating missing tables on
/// the way. A numeric segment indexes an array (`probes.0.radius`, or
/// `probes[0].radius`).
fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let key = &bracket_indices_as_segments(key)?;
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("key `{key}` has an empty segment"));
    }
    let (last, parents) = parts.split_last().expect("split yields one part at least");
    let Some((first, rest)) = parents.split_first() else {
        table.insert((*last).to_owned(), value);
        return Ok(());
    };
    let mut cursor: &mut toml::Value = table
        .entry((*first).to_owned())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    for (depth, part) in rest.iter().enumerate() {
        let at = &parents[..=depth];
        cursor = match cursor {
            toml::Value::Table(t) => t
                .entry((*part).to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new())),
            toml::Value::Array(a) => index(a, part, at)?,
            _ => return Err(not_a_table(at, part)),
        };
    }
    match cursor {
        toml::Value::Table(t) => {
            t.insert((*last).to_owned(), value);
        }
        toml::Value::Array(a) => *index(a, last, parents)? = value,
        _ => return Err(not_a_table(parents, last)),
    }
    Ok(())
}

fn index<'a>(
    a: &'a mut [toml::Value],
    part: &str,
    at: &[&str],
) -> Result<&'a mut toml::Value, String> {
    let path = at.join(".");
    let Ok(i) = part.parse::<usize>() else {
        return Err(format!(
            "`{path}` is a list: index it with a number, e.g. `{path}.0`"
        ));
    };
    let len = a.len();
    a.get_mut(i).ok_or_else(|| {
        format!("`{path}.{i}`: index {i} is out of range (the list has {len} entries)")
    })
}

fn not_a_table(at: &[&str], part: &str) -> String {
    format!(
        "`{}` is a value, not a table: it has no key `{part}`",
        at.join(".")
    )
}

/// The first key of `input` that `known` (the scene written back out, every
/// field present) lacks: a key that deserialisation ignored, as
/// `(dotted path, the nearest known key at that level)`.
///
/// Serde cannot refuse these itself: `deny_unknown_fields` does not combine
/// with the `flatten` of [`Numerics::method`], and it is not enforced on the
/// variants of internally tagged enums (a `gamma` under `ppe.source = { kind
/// = "number_density" }` passes silently). `serde_ignored` misses both as
/// well (such keys are buffered, never handed to it as ignored), so every
/// scene is compared with its serialisation instead.
fn unknown_key(
    input: &toml::Table,
    known: &toml::Table,
    at: &str,
) -> Option<(String, Option<String>)> {
    for (k, v) in input {
        let path = if at.is_empty() {
            k.clone()
        } else {
            format!("{at}.{k}")
        };
        let Some(w) = known.get(k) else {
            return Some((path, nearest_key(k, known)));
        };
        match (v, w) {
            (toml::Value::Table(a), toml::Value::Table(b)) => {
                if let Some(found) = unknown_key(a, b, &path) {
                    return Some(found);
                }
            }
            (toml::Value::Array(a), toml::Value::Array(b)) => {
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    if let (toml::Value::Table(x), toml::Value::Table(y)) = (x, y) {
                        if let Some(found) = unknown_key(x, y, &format!("{path}.{i}")) {
                            return Some(found);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// The key of `known` closest to `key` (at most 2 edits, or one of them
/// starts with the other), if any.
fn nearest_key(key: &str, known: &toml::Table) -> Option<String> {
    known
        .keys()
        .map(|k| (edit_distance(key, k), k))
        .filter(|(d, k)| *d <= 2 || k.starts_with(key) || key.starts_with(k.as_str()))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k.clone())
}

/// Levenshtein distance of two short strings, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diagonal + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// `Err` naming the first key of `input` that `scene` does not have.
fn refuse_unknown_keys(input: &toml::Table, scene: &Scene) -> Result<(), String> {
    let known = toml::Table::try_from(scene).expect("a scene serialises to TOML");
    match unknown_key(input, &known, "") {
        None => Ok(()),
        Some((key, nearest)) => {
            let hint = nearest.map_or(String::new(), |k| format!("did you mean `{k}`? "));
            Err(format!(
                "unknown key `{key}`: no such field here ({hint}check the spelling, and that it belongs to the chosen `kind`)"
            ))
        }
    }
}

/// Deserialises a scene from TOML text and refuses keys it ignored.
fn scene_from_text(text: &str) -> Result<Scene, toml::de::Error> {
    let input: toml::Table = toml::from_str(text)?;
    let scene: Scene = toml::from_str(text).map_err(|e| match method_key_error(&input) {
        Some(message) => serde::de::Error::custom(message),
        None => e,
    })?;
    refuse_unknown_keys(&input, &scene).map_err(serde::de::Error::custom)?;
    Ok(scene)
}

/// Deserialises a scene from a table and refuses keys it ignored.
fn scene_from_table(table: toml::Table) -> Result<Scene, String> {
    let scene: Scene = table.clone().try_into().map_err(|e: toml::de::Error| {
        method_key_error(&table).unwrap_or_else(|| e.message().trim_end().to_owned())
    })?;
    refuse_unknown_keys(&table, &scene)?;
    Ok(scene)
}

/// The first `[numerics]` key whose value [`Method`] cannot take, and why:
/// `flatten` buffers the table, so serde's own error does not name the key.
fn method_key_error(input: &toml::Table) -> Option<String> {
    let numerics = input.get("numerics")?.as_table()?;
    numerics.iter().find_map(|(key, value)| {
        let one = toml::Table::from_iter([(key.clone(), value.clone())]);
        one.try_into::<Method>()
            .err()
            .map(|e| format!("`numerics.{key}`: {}", e.message().trim_end()))
    })
}

/// The key and the value of an override `KEY=VALUE`.
fn split_override(spec: &str) -> Result<(&str, toml::Value), String> {
    let Some((key, value)) = spec.split_once('=') else {
        return Err("expected KEY=VALUE, e.g. numerics.particle_spacing=0.02".into());
    };
    let key = key.trim();
    if key.is_empty() {
        return Err("the key before `=` is empty".into());
    }
    Ok((key, parse_value(value)?))
}

impl Scene {
    /// Parses a scene from TOML text (no overrides).
    pub fn from_toml_str(text: &str) -> Result<Self, SceneError> {
        Self::from_toml_str_with(text, &[], None)
    }

    /// Reads a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        Self::load_with(path, &[])
    }

    /// Reads a scene file and applies `KEY=VALUE` overrides in order
    /// (see [`Scene::apply_override`]).
    pub fn load_with(path: impl AsRef<Path>, overrides: &[String]) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str_with(&text, overrides, Some(path))
    }

    /// Parses TOML text and applies overrides; `source` names the file in
    /// error messages.
    ///
    /// If the text alone is a valid scene, each override is applied to the
    /// complete scene (defaults filled in), so `numerics.radii.laplacian=4`
    /// works without a `[numerics.radii]` table in the file; otherwise the
    /// overrides are set in the file's table before it is read, so an
    /// override can supply a field the file lacks.
    pub fn from_toml_str_with(
        text: &str,
        overrides: &[String],
        source: Option<&Path>,
    ) -> Result<Self, SceneError> {
        let file = file_label(source);
        let parse_err = |e: toml::de::Error| SceneError::Parse {
            file: file.clone(),
            message: e.to_string().trim_end().to_owned(),
        };
        match scene_from_text(text) {
            Ok(mut scene) => {
                scene.source = source.map(Path::to_path_buf);
                for spec in overrides {
                    scene.apply_override(spec)?;
                }
                Ok(scene)
            }
            Err(e) if overrides.is_empty() => Err(parse_err(e)),
            Err(first) => {
                let mut table: toml::Table = toml::from_str(text).map_err(parse_err)?;
                for spec in overrides {
                    let (key, value) =
                        split_override(spec).map_err(|message| SceneError::Override {
                            file: file.clone(),
                            spec: spec.clone(),
                            message,
                        })?;
                    set_dotted(&mut table, key, value).map_err(|message| SceneError::Override {
                        file: file.clone(),
                        spec: spec.clone(),
                        message,
                    })?;
                }
                let mut scene = scene_from_table(table).map_err(|e| SceneError::Parse {
                    file: file.clone(),
                    message: format!(
                        "{e} (after the overrides {}; without them: {})",
                        overrides.join(" "),
                        first.message()
                    ),
                })?;
                scene.source = source.map(Path::to_path_buf);
                Ok(scene)
            }
        }
    }

    /// Applies one override `KEY=VALUE`, e.g.
    /// `numerics.particle_spacing=0.02` or
    /// `numerics.viscosity={ kind = "constant_eddy", nu_t = 0.002 }`.
    ///
    /// The scene is written to a TOML table, the dotted key set (missing
    /// tables are created; a numeric segment indexes a list, as in
    /// `probes.0.radius` or `probes[0].radius`), and the table read back.
    /// VALUE is parsed as a TOML value; a bare word that is not one
    /// (`koshizuka1996`) is taken as a string. An unknown key is an error naming it; on any error the scene
    /// is left unchanged.
    pub fn apply_override(&mut self, spec: &str) -> Result<(), SceneError> {
        let file = file_label(self.source.as_deref());
        let err = |message: String| SceneError::Override {
            file: file.clone(),
            spec: spec.to_owned(),
            message,
        };
        let (key, value) = split_override(spec).map_err(err)?;
        let mut table = toml::Table::try_from(&*self).map_err(|e| err(e.to_string()))?;
        set_dotted(&mut table, key, value).map_err(err)?;
        let mut scene = scene_from_table(table).map_err(|e| {
            // A message that starts with a key names it already.
            err(if e.starts_with('`') {
                e
            } else {
                format!("`{key}`: {e}")
            })
        })?;
        scene.source = self.source.take();
        *self = scene;
        Ok(())
    }
}
