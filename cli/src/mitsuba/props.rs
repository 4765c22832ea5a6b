//! Reading an element's attributes and properties: `$` defaults, numbers,
//! colours, transforms, and which properties were used.

use super::materials::texture_mean;
use crate::json::SceneError;
use glam::{DMat4, DVec3, DVec4};
use roxmltree::{Document, Node};
use std::collections::HashMap;
use std::path::Path;

/// A property of an element: its value and where it is.
#[derive(Clone, Debug)]
pub(super) enum Value {
    Number(f64),
    Integer(i64),
    Bool(bool),
    Text(String),
    Vector(DVec3),
    Color(DVec3),
    /// The matrix, and the lookat's origin, target and up when the transform
    /// is one `<lookat>` alone.
    Transform(DMat4, Option<[DVec3; 3]>),
    Ref(String),
    /// A nested object (the element itself is kept beside the value).
    Object,
}

/// Where an element is, for messages: `file:line:column`.
pub(super) fn at(file: &str, doc: &Document, node: Node) -> String {
    let p = doc.text_pos_at(node.range().start);
    format!("{file}:{}:{}", p.row, p.col)
}

/// `<tag type="t">`, `<tag name="n">` or `<tag>`.
pub(super) fn describe(node: Node) -> String {
    let tag = node.tag_name().name();
    if let Some(t) = node.attribute("type") {
        format!("<{tag} type=\"{t}\">")
    } else if let Some(n) = node.attribute("name") {
        format!("<{tag} name=\"{n}\">")
    } else {
        format!("<{tag}>")
    }
}

/// One file's reading state: its name, text and folder, and the defaults.
pub(super) struct FileCtx<'d, 'i> {
    pub(super) name: &'d str,
    pub(super) doc: &'d Document<'i>,
    pub(super) dir: &'d Path,
    pub(super) defaults: HashMap<String, String>,
    /// `--approximate`: stand-ins for what psurf cannot render ([`FileCtx::stand_in`]).
    pub(super) approximate: bool,
    /// The substitutions made, for the scene's warnings.
    pub(super) notes: std::cell::RefCell<Vec<String>>,
}

impl FileCtx<'_, '_> {
    /// Under `--approximate`, records that `node` is replaced by `stand_in`
    /// (a warning); otherwise the error that psurf does not support it.
    pub(super) fn stand_in(&self, node: Node, supported: &str, stand_in: &str) -> Result<(), SceneError> {
        if !self.approximate {
            return Err(self.unsupported(node, supported));
        }
        self.notes.borrow_mut().push(format!(
            "{}: {} is not supported; --approximate: {stand_in}",
            at(self.name, self.doc, node),
            describe(node)
        ));
        Ok(())
    }

    pub(super) fn error(&self, node: Node, expected: impl Into<String>, found: impl Into<String>) -> SceneError {
        SceneError {
            file: at(self.name, self.doc, node),
            path: String::new(),
            found: found.into(),
            expected: expected.into(),
        }
    }

    /// An element psurf cannot render.
    pub(super) fn unsupported(&self, node: Node, supported: &str) -> SceneError {
        self.error(
            node,
            supported.to_owned(),
            format!("{}, which psurf does not support", describe(node)),
        )
    }

    /// Attribute `name` with `$name` defaults substituted.
    pub(super) fn attr(&self, node: Node, name: &str) -> Result<Option<String>, SceneError> {
        let Some(raw) = node.attribute(name) else {
            return Ok(None);
        };
        let mut out = String::new();
        let mut rest = raw;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let tail = &rest[i + 1..];
            let len = tail
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(tail.len());
            let key = &tail[..len];
            let v = self.defaults.get(key).ok_or_else(|| {
                self.error(
                    node,
                    format!("a parameter defined by <default name=\"{key}\" value=\"...\">"),
                    format!("${key} in attribute `{name}`, which no <default> defines"),
                )
            })?;
            out.push_str(v);
            rest = &tail[len..];
        }
        out.push_str(rest);
        Ok(Some(out))
    }

    pub(super) fn req_attr(&self, node: Node, name: &str) -> Result<String, SceneError> {
        self.attr(node, name)?.ok_or_else(|| {
            self.error(
                node,
                format!("an attribute `{name}`"),
                format!("{} without one", describe(node)),
            )
        })
    }

    pub(super) fn number(&self, node: Node, attr: &str, text: &str) -> Result<f64, SceneError> {
        match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.error(
                node,
                format!("a finite number in `{attr}`"),
                format!("\"{text}\" in {}", describe(node)),
            )),
        }
    }

    /// Numbers separated by commas or spaces.
    pub(super) fn numbers(&self, node: Node, attr: &str, text: &str) -> Result<Vec<f64>, SceneError> {
        text.split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(|s| self.number(node, attr, s))
            .collect()
    }

    /// `x`, `y`, `z` attributes (default `missing`), or `value` of 1 or 3 numbers.
    pub(super) fn triple(&self, node: Node, missing: f64) -> Result<DVec3, SceneError> {
        if let Some(v) = self.attr(node, "value")? {
            let n = self.numbers(node, "value", &v)?;
            return match n.len() {
                1 => Ok(DVec3::splat(n[0])),
                3 => Ok(DVec3::new(n[0], n[1], n[2])),
                _ => Err(self.error(node, "1 or 3 numbers in `value`", format!("\"{v}\""))),
            };
        }
        let mut c = [missing; 3];
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            if let Some(v) = self.attr(node, name)? {
                c[k] = self.number(node, name, &v)?;
            }
        }
        Ok(DVec3::from(c))
    }

    /// The value of a property element.
    pub(super) fn value(&self, node: Node) -> Result<Value, SceneError> {
        let tag = node.tag_name().name();
        Ok(match tag {
            "float" => Value::Number(self.number(node, "value", &self.req_attr(node, "value")?)?),
            "integer" => {
                let v = self.req_attr(node, "value")?;
                Value::Integer(
                    v.trim().parse().map_err(|_| {
                        self.error(node, "an integer in `value`", format!("\"{v}\" in {}", describe(node)))
                    })?,
                )
            }
            "boolean" => {
                let v = self.req_attr(node, "value")?;
                Value::Bool(match v.trim() {
                    "true" => true,
                    "false" => false,
                    _ => {
                        return Err(self.error(
                            node,
                            "\"true\" or \"false\" in `value`",
                            format!("\"{v}\" in {}", describe(node)),
                        ));
                    }
                })
            }
            "string" => Value::Text(self.req_attr(node, "value")?),
            "point" | "vector" => Value::Vector(self.triple(node, 0.0)?),
            "rgb" => {
                let v = self.req_attr(node, "value")?;
                let n = self.numbers(node, "value", &v)?;
                Value::Color(match n.len() {
                    1 => DVec3::splat(n[0]),
                    3 => DVec3::new(n[0], n[1], n[2]),
                    _ => return Err(self.error(node, "1 or 3 numbers in `value`", format!("\"{v}\""))),
                })
            }
            "spectrum" => {
                let v = self.req_attr(node, "value")?;
                if v.contains(':') || node.attribute("filename").is_some() {
                    return Err(self.error(
                        node,
                        "a constant spectrum (<spectrum value=\"v\">) or <rgb>",
                        format!("spectral data \"{v}\", which psurf does not support"),
                    ));
                }
                Value::Color(DVec3::splat(self.number(node, "value", &v)?))
            }
            "transform" => {
                let (m, look) = self.transform(node)?;
                Value::Transform(m, look)
            }
            "ref" => Value::Ref(self.req_attr(node, "id")?),
            "bsdf" | "medium" | "phase" | "emitter" | "film" | "sampler" | "rfilter" | "texture" | "shape"
            | "volume" => Value::Object,
            _ => {
                return Err(self.error(
                    node,
                    "a property (float, integer, boolean, string, point, vector, rgb, spectrum, transform, ref) or a nested object",
                    describe(node),
                ));
            }
        })
    }

    /// A `<transform>`: its steps applied in order (each one after those
    /// before it); and a lone `<lookat>`'s origin, target and up.
    pub(super) fn transform(&self, node: Node) -> Result<(DMat4, Option<[DVec3; 3]>), SceneError> {
        let mut m = DMat4::IDENTITY;
        let steps: Vec<Node> = node.children().filter(Node::is_element).collect();
        let mut look = None;
        for &step in &steps {
            let t = match step.tag_name().name() {
                "translate" => DMat4::from_translation(self.triple(step, 0.0)?),
                "scale" => {
                    let s = self.triple(step, 1.0)?;
                    DMat4::from_scale(s)
                }
                "rotate" => {
                    let axis = self.triple(step, 0.0)?;
                    let angle = self.number(step, "angle", &self.req_attr(step, "angle")?)?;
                    let axis = axis
                        .try_normalize()
                        .ok_or_else(|| self.error(step, "a non-zero rotation axis (x, y, z)", "a zero axis"))?;
                    DMat4::from_axis_angle(axis, angle.to_radians())
                }
                "matrix" => {
                    let v = self.req_attr(step, "value")?;
                    let n = self.numbers(step, "value", &v)?;
                    match n.len() {
                        16 => DMat4::from_cols_array(&[
                            n[0], n[4], n[8], n[12], n[1], n[5], n[9], n[13], n[2], n[6], n[10], n[14], n[3], n[7],
                            n[11], n[15],
                        ]),
                        9 => DMat4::from_cols_array(&[
                            n[0], n[3], n[6], 0.0, n[1], n[4], n[7], 0.0, n[2], n[5], n[8], 0.0, 0.0, 0.0, 0.0, 1.0,
                        ]),
                        _ => {
                            return Err(self.error(
                                step,
                                "16 (4x4) or 9 (3x3) numbers in `value`, row by row",
                                format!("{} numbers", n.len()),
                            ));
                        }
                    }
                }
                "lookat" => {
                    let vec = |name: &str| -> Result<DVec3, SceneError> {
                        let v = self.req_attr(step, name)?;
                        let n = self.numbers(step, name, &v)?;
                        if n.len() != 3 {
                            return Err(self.error(step, format!("3 numbers in `{name}`"), format!("\"{v}\"")));
                        }
                        Ok(DVec3::new(n[0], n[1], n[2]))
                    };
                    let origin = vec("origin")?;
                    let target = vec("target")?;
                    let up = match step.attribute("up") {
                        Some(_) => vec("up")?,
                        None => DVec3::Y,
                    };
                    if steps.len() == 1 {
                        look = Some([origin, target, up]);
                    }
                    look_at(origin, target, up).ok_or_else(|| {
                        self.error(
                            step,
                            "a target apart from the origin and an up vector not along the view",
                            "a degenerate <lookat>",
                        )
                    })?
                }
                _ => {
                    return Err(self.error(step, "translate, rotate, scale, matrix or lookat", describe(step)));
                }
            };
            m = t * m;
        }
        if !m.is_finite() {
            return Err(self.error(node, "a finite transform", "non-finite entries"));
        }
        Ok((m, look))
    }
}

/// Mitsuba's `lookat`: +z towards the target, +y the up vector made
/// orthogonal, +x = up × dir (the image's right is -x).
pub(super) fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - origin).try_normalize()?;
    let left = up.cross(dir).try_normalize()?;
    let new_up = dir.cross(left);
    Some(DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        DVec4::new(origin.x, origin.y, origin.z, 1.0),
    ))
}

/// An element's properties, each used at most once; what is left unused at
/// the end is named as unsupported ([`Props::done`]).
pub(super) struct Props<'a, 'i> {
    pub(super) node: Node<'a, 'i>,
    pub(super) children: Vec<Node<'a, 'i>>,
    pub(super) items: Vec<(String, Value, usize)>,
    pub(super) used: Vec<bool>,
}

impl<'a, 'i> Props<'a, 'i> {
    pub(super) fn read(cx: &FileCtx<'a, 'i>, node: Node<'a, 'i>) -> Result<Self, SceneError> {
        let children: Vec<Node> = node.children().filter(Node::is_element).collect();
        let mut items = Vec::new();
        for (i, &c) in children.iter().enumerate() {
            let value = cx.value(c)?;
            let name = match cx.attr(c, "name")? {
                Some(n) => n,
                None => c.tag_name().name().to_owned(),
            };
            items.push((name, value, i));
        }
        let used = vec![false; items.len()];
        Ok(Props {
            node,
            children,
            items,
            used,
        })
    }

    /// The property `name`, marked used.
    pub(super) fn take(&mut self, name: &str) -> Option<(Value, Node<'a, 'i>)> {
        let k = self.items.iter().position(|(n, _, _)| n == name)?;
        self.used[k] = true;
        Some((self.items[k].1.clone(), self.children[self.items[k].2]))
    }

    /// The nested objects and references not yet used, in order.
    pub(super) fn take_objects(&mut self) -> Vec<(Value, Node<'a, 'i>, String)> {
        let mut out = Vec::new();
        for k in 0..self.items.len() {
            if !self.used[k] && matches!(self.items[k].1, Value::Object | Value::Ref(_)) {
                self.used[k] = true;
                out.push((
                    self.items[k].1.clone(),
                    self.children[self.items[k].2],
                    self.items[k].0.clone(),
                ));
            }
        }
        out
    }

    /// The property `name` as `get` reads its value, with its element; an
    /// error naming `kind` (`a <float`, ...) if `get` refuses it.
    fn typed<T>(
        &mut self,
        cx: &FileCtx,
        name: &str,
        kind: &str,
        get: impl FnOnce(Value) -> Option<T>,
    ) -> Result<Option<(T, Node<'a, 'i>)>, SceneError> {
        let Some((v, n)) = self.take(name) else {
            return Ok(None);
        };
        match get(v) {
            Some(t) => Ok(Some((t, n))),
            None => Err(cx.error(n, format!("{kind} name=\"{name}\">"), describe(n))),
        }
    }

    pub(super) fn number(&mut self, cx: &FileCtx, name: &str) -> Result<Option<f64>, SceneError> {
        let v = self.typed(cx, name, "a <float", |v| match v {
            Value::Number(x) => Some(x),
            Value::Integer(i) => Some(i as f64),
            _ => None,
        })?;
        Ok(v.map(|(x, _)| x))
    }

    pub(super) fn integer(&mut self, cx: &FileCtx, name: &str) -> Result<Option<i64>, SceneError> {
        let v = self.typed(cx, name, "an <integer", |v| match v {
            Value::Integer(i) => Some(i),
            _ => None,
        })?;
        Ok(v.map(|(i, _)| i))
    }

    pub(super) fn boolean(&mut self, cx: &FileCtx, name: &str) -> Result<bool, SceneError> {
        let v = self.typed(cx, name, "a <boolean", |v| match v {
            Value::Bool(b) => Some(b),
            _ => None,
        })?;
        Ok(v.is_some_and(|(b, _)| b))
    }

    pub(super) fn text(&mut self, cx: &FileCtx, name: &str) -> Result<Option<(String, Node<'a, 'i>)>, SceneError> {
        self.typed(cx, name, "a <string", |v| match v {
            Value::Text(t) => Some(t),
            _ => None,
        })
    }

    pub(super) fn point(&mut self, cx: &FileCtx, name: &str) -> Result<Option<DVec3>, SceneError> {
        let v = self.typed(cx, name, "a <point", |v| match v {
            Value::Vector(p) => Some(p),
            _ => None,
        })?;
        Ok(v.map(|(p, _)| p))
    }

    pub(super) fn transform(&mut self, cx: &FileCtx, name: &str) -> Result<DMat4, SceneError> {
        Ok(self.transform_and_look(cx, name)?.0)
    }

    /// [`Props::transform`], and a lone `<lookat>`'s origin, target and up.
    pub(super) fn transform_and_look(
        &mut self,
        cx: &FileCtx,
        name: &str,
    ) -> Result<(DMat4, Option<[DVec3; 3]>), SceneError> {
        match self.take(name) {
            None => Ok((DMat4::IDENTITY, None)),
            Some((Value::Transform(m, look), _)) => Ok((m, look)),
            Some((_, n)) => Err(cx.error(n, format!("a <transform name=\"{name}\">"), describe(n))),
        }
    }

    /// A colour: <rgb>, a constant <spectrum> or a <float>; a texture is
    /// named as unsupported.
    pub(super) fn color(&mut self, cx: &FileCtx, name: &str) -> Result<Option<(DVec3, Node<'a, 'i>)>, SceneError> {
        match self.take(name) {
            None => Ok(None),
            Some((Value::Color(c), n)) => Ok(Some((c, n))),
            Some((Value::Number(v), n)) => Ok(Some((DVec3::splat(v), n))),
            Some((Value::Object, n)) if n.tag_name().name() == "texture" => {
                let supported = format!("a constant colour for `{name}` (<rgb>, <spectrum value=\"v\"> or <float>)");
                if !cx.approximate {
                    return Err(cx.unsupported(n, &supported));
                }
                let mean = texture_mean(cx, n)?;
                cx.stand_in(n, &supported, &format!("its mean colour {mean}"))?;
                Ok(Some((mean, n)))
            }
            Some((_, n)) => Err(cx.error(
                n,
                format!("a colour for `{name}` (<rgb>, <spectrum> or <float>)"),
                describe(n),
            )),
        }
    }

    /// Marks `names` used: properties psurf reads but does not need.
    pub(super) fn ignore(&mut self, names: &[&str]) {
        for name in names {
            let _ = self.take(name);
        }
    }

    /// Fails on the first property not used.
    pub(super) fn done(&self, cx: &FileCtx) -> Result<(), SceneError> {
        for (k, (name, _, i)) in self.items.iter().enumerate() {
            if !self.used[k] {
                let n = self.children[*i];
                if cx.approximate {
                    cx.stand_in(n, "", &format!("property `{name}` of {} ignored", describe(self.node)))?;
                    continue;
                }
                return Err(cx.error(
                    n,
                    format!("a property that {} of psurf reads", describe(self.node)),
                    format!("`{name}` ({}), which psurf does not support", describe(n)),
                ));
            }
        }
        Ok(())
    }
}
