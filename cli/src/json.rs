//! A JSON value tree and a reader that tracks the JSON path of every field,
//! so that every scene error names the file, the field, what was found and
//! what was expected.
//!
//! Files are parsed with `json5`, a superset of JSON, so that the `NaN` and
//! `Infinity` literals that some writers emit (Python's `json.dumps`) reach
//! validation and are reported as bad values instead of syntax errors.

use core::fmt;
use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

/// A parsed JSON value. Object keys keep their order.
#[derive(Clone, Debug, PartialEq)]
pub enum Json {
    /// `null`.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// Any number, including NaN and ±Infinity.
    Num(f64),
    /// A string.
    Str(String),
    /// An array.
    Arr(Vec<Json>),
    /// An object.
    Obj(Vec<(String, Json)>),
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Json;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a JSON value")
            }
            fn visit_unit<E>(self) -> Result<Json, E> {
                Ok(Json::Null)
            }
            fn visit_none<E>(self) -> Result<Json, E> {
                Ok(Json::Null)
            }
            fn visit_bool<E>(self, b: bool) -> Result<Json, E> {
                Ok(Json::Bool(b))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Json, E> {
                Ok(Json::Num(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Json, E> {
                Ok(Json::Num(v as f64))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Json, E> {
                Ok(Json::Num(v))
            }
            fn visit_str<E>(self, v: &str) -> Result<Json, E> {
                Ok(Json::Str(v.to_owned()))
            }
            fn visit_string<E>(self, v: String) -> Result<Json, E> {
                Ok(Json::Str(v))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element()? {
                    v.push(x);
                }
                Ok(Json::Arr(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
                let mut v = Vec::new();
                while let Some((k, x)) = a.next_entry::<String, Json>()? {
                    v.push((k, x));
                }
                Ok(Json::Obj(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// A bad scene: which file, which field, what was found, what was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneError {
    /// The scene (or OBJ) file.
    pub file: String,
    /// The JSON path of the field, e.g. `lights[2].edge_v`; empty for the whole file.
    pub path: String,
    /// What the file holds there.
    pub found: String,
    /// What was expected.
    pub expected: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}: expected {}, found {}", self.file, self.expected, self.found)
        } else {
            write!(
                f,
                "{}: field `{}`: expected {}, found {}",
                self.file, self.path, self.expected, self.found
            )
        }
    }
}

impl std::error::Error for SceneError {}

/// Parses a JSON (or JSON5) document.
pub fn parse(file: &str, text: &str) -> Result<Json, SceneError> {
    json5::from_str::<Json>(text).map_err(|e| SceneError {
        file: file.to_owned(),
        path: String::new(),
        found: format!("a syntax error ({e})"),
        expected: "a JSON document".to_owned(),
    })
}

/// A short description of a value for error messages.
pub fn describe(v: &Json) -> String {
    match v {
        Json::Null => "null".into(),
        Json::Bool(b) => b.to_string(),
        Json::Num(x) if x.is_nan() => "NaN".into(),
        Json::Num(x) if x.is_infinite() => if *x > 0.0 { "Infinity" } else { "-Infinity" }.into(),
        Json::Num(x) => format!("{x}"),
        Json::Str(s) if s.chars().count() > 40 => {
            format!("a string \"{}…\"", s.chars().take(40).collect::<String>())
        }
        Json::Str(s) => format!("\"{s}\""),
        Json::Arr(a) if a.len() <= 4 && a.iter().all(|x| matches!(x, Json::Num(_))) => {
            format!("[{}]", a.iter().map(describe).collect::<Vec<_>>().join(", "))
        }
        Json::Arr(a) => format!("an array of {} element{}", a.len(), if a.len() == 1 { "" } else { "s" }),
        Json::Obj(_) => "an object".into(),
    }
}

/// A value together with its location, for typed reading.
#[derive(Clone, Copy)]
pub struct Node<'a> {
    /// The value.
    pub value: &'a Json,
    file: &'a str,
    path: &'a str,
}

/// Owned path storage for [`Node`]s created from object fields and array elements.
pub struct Located<'a> {
    value: &'a Json,
    file: &'a str,
    path: String,
}

impl<'a> Located<'a> {
    /// The root of a document.
    pub fn root(file: &'a str, value: &'a Json) -> Self {
        Located {
            value,
            file,
            path: String::new(),
        }
    }

    /// A borrowed view for reading.
    pub fn node(&self) -> Node<'_> {
        Node {
            value: self.value,
            file: self.file,
            path: &self.path,
        }
    }
}

impl<'a> Node<'a> {
    /// The JSON path.
    pub fn path(&self) -> &str {
        self.path
    }

    /// The file.
    pub fn file(&self) -> &str {
        self.file
    }

    /// An error at this node.
    pub fn error(&self, expected: impl Into<String>) -> SceneError {
        self.error_found(expected, describe(self.value))
    }

    /// An error at this node with a custom description of what was found.
    pub fn error_found(&self, expected: impl Into<String>, found: impl Into<String>) -> SceneError {
        SceneError {
            file: self.file.to_owned(),
            path: self.path.to_owned(),
            found: found.into(),
            expected: expected.into(),
        }
    }

    fn child_path(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// Reads an object.
    pub fn object(&self, allowed: &'static [&'static str]) -> Result<Object<'a>, SceneError> {
        match self.value {
            Json::Obj(entries) => {
                let obj = Object {
                    entries,
                    file: self.file,
                    path: self.path.to_owned(),
                    allowed,
                };
                obj.check_keys()?;
                Ok(obj)
            }
            _ => Err(self.error("an object")),
        }
    }

    /// Reads an array.
    pub fn array(&self) -> Result<Vec<Located<'a>>, SceneError> {
        match self.value {
            Json::Arr(items) => Ok(items
                .iter()
                .enumerate()
                .map(|(i, value)| Located {
                    value,
                    file: self.file,
                    path: format!("{}[{i}]", self.path),
                })
                .collect()),
            _ => Err(self.error("an array")),
        }
    }

    /// Reads a finite number that fits an f32.
    pub fn number(&self) -> Result<f32, SceneError> {
        match self.value {
            Json::Num(x) if x.is_finite() && x.abs() <= f32::MAX as f64 => Ok(*x as f32),
            Json::Num(_) => Err(self.error("a finite number")),
            _ => Err(self.error("a number")),
        }
    }

    /// Reads a number in `[lo, hi]` (inclusive flags per end).
    pub fn number_in(&self, lo: f32, lo_incl: bool, hi: f32, hi_incl: bool) -> Result<f32, SceneError> {
        let x = self.number()?;
        let ok_lo = if lo_incl { x >= lo } else { x > lo };
        let ok_hi = if hi_incl { x <= hi } else { x < hi };
        if ok_lo && ok_hi {
            Ok(x)
        } else {
            let range = format!(
                "a number in {}{lo}, {hi}{}",
                if lo_incl { "[" } else { "(" },
                if hi_incl { "]" } else { ")" }
            );
            Err(self.error(range))
        }
    }

    /// Reads a positive finite number.
    pub fn positive(&self) -> Result<f32, SceneError> {
        let x = self.number()?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.error("a positive number"))
        }
    }

    /// Reads `[x, y, z]` of finite numbers.
    pub fn vec3(&self) -> Result<glam::Vec3, SceneError> {
        let expected = "an array of 3 finite numbers [x, y, z]";
        match self.value {
            Json::Arr(a) if a.len() == 3 => {
                let mut v = [0.0; 3];
                for (i, x) in a.iter().enumerate() {
                    match x {
                        Json::Num(n) if n.is_finite() && n.abs() <= f32::MAX as f64 => v[i] = *n as f32,
                        _ => {
                            return Err(self.error_found(expected, format!("{} at index {i}", describe(x))));
                        }
                    }
                }
                Ok(glam::Vec3::from(v))
            }
            _ => Err(self.error(expected)),
        }
    }

    /// Reads a non-zero vector.
    pub fn direction(&self) -> Result<glam::Vec3, SceneError> {
        let v = self.vec3()?;
        if v.length_squared() > 0.0 && v.length_squared().is_finite() {
            Ok(v)
        } else {
            Err(self.error("a non-zero vector"))
        }
    }

    /// Reads a colour: a scalar or `[r, g, b]`, each finite and `>= 0`
    /// (and `<= max` if given).
    pub fn rgb(&self, max: Option<f32>) -> Result<glam::Vec3, SceneError> {
        let range = match max {
            Some(m) => format!("in [0, {m}]"),
            None => ">= 0".to_owned(),
        };
        let expected = format!("a number {range} or an array [r, g, b] of numbers {range}");
        let v = match self.value {
            Json::Num(_) => glam::Vec3::splat(self.number().map_err(|_| self.error(expected.clone()))?),
            Json::Arr(_) => self.vec3().map_err(|e| SceneError {
                expected: expected.clone(),
                ..e
            })?,
            _ => return Err(self.error(expected)),
        };
        let ok = v.cmpge(glam::Vec3::ZERO).all() && max.is_none_or(|m| v.cmple(glam::Vec3::splat(m)).all());
        if ok { Ok(v) } else { Err(self.error(expected)) }
    }

    /// Reads a string.
    pub fn string(&self) -> Result<&'a str, SceneError> {
        match self.value {
            Json::Str(s) => Ok(s),
            _ => Err(self.error("a string")),
        }
    }

    /// Reads an integer in `[lo, hi]`.
    pub fn integer(&self, lo: u64, hi: u64) -> Result<u64, SceneError> {
        let expected = format!("an integer in [{lo}, {hi}]");
        match self.value {
            Json::Num(x) if x.fract() == 0.0 && *x >= lo as f64 && *x <= hi as f64 => Ok(*x as u64),
            _ => Err(self.error(expected)),
        }
    }
}

/// An object being read: every key must be allowed, and required keys present.
pub struct Object<'a> {
    entries: &'a [(String, Json)],
    file: &'a str,
    path: String,
    allowed: &'static [&'static str],
}

impl<'a> Object<'a> {
    fn check_keys(&self) -> Result<(), SceneError> {
        for (i, (k, v)) in self.entries.iter().enumerate() {
            let path = if self.path.is_empty() {
                k.clone()
            } else {
                format!("{}.{k}", self.path)
            };
            if !self.allowed.contains(&k.as_str()) {
                return Err(SceneError {
                    file: self.file.to_owned(),
                    path,
                    found: format!("an unknown field (value {})", describe(v)),
                    expected: format!("one of the fields {}", self.allowed.join(", ")),
                });
            }
            if self.entries[..i].iter().any(|(k2, _)| k2 == k) {
                return Err(SceneError {
                    file: self.file.to_owned(),
                    path,
                    found: "the field a second time".to_owned(),
                    expected: "each field at most once".to_owned(),
                });
            }
        }
        Ok(())
    }

    /// The JSON path of the object.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The field, if present.
    pub fn get(&self, key: &str) -> Option<Located<'a>> {
        let i = self.entries.iter().position(|(k, _)| k == key)?;
        Some(Located {
            value: &self.entries[i].1,
            file: self.file,
            path: Node {
                value: &Json::Null,
                file: self.file,
                path: &self.path,
            }
            .child_path(key),
        })
    }

    /// The field, which must be present; `expected` describes it for the error.
    pub fn req(&self, key: &str, expected: &str) -> Result<Located<'a>, SceneError> {
        self.get(key).ok_or_else(|| SceneError {
            file: self.file.to_owned(),
            path: Node {
                value: &Json::Null,
                file: self.file,
                path: &self.path,
            }
            .child_path(key),
            found: "nothing (the field is missing)".to_owned(),
            expected: expected.to_owned(),
        })
    }
}
