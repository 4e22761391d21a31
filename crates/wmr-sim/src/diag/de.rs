//! The path-tracking serde deserializer over a [`Document`](super::Document)'s values: every
//! value knows its key path ([`Node`], a linked list through the call stack), so an error deep
//! in a sub-table names its full path; serde's error constructors are overridden to keep what
//! went wrong structured ([`Kind`]); fixed-size arrays given extra elements are recorded
//! ([`Ctx`]) instead of silently cut; and the tables of a tagged enum yield `kind` first.

use super::path::{key_path, Seg};
use super::tagged::TAGGED;
use crate::text::num;
use serde::de::{self, DeserializeSeed, Unexpected, Visitor};
use std::cell::RefCell;
use std::fmt;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The key path of a value being deserialised: a linked list through the call stack.
pub(super) enum Node<'a> {
    Root,
    Key(&'a Node<'a>, &'a str),
    Index(&'a Node<'a>, usize),
}

impl Node<'_> {
    fn segs(&self) -> Vec<Seg> {
        let mut v = Vec::new();
        let mut n = self;
        loop {
            match n {
                Node::Root => break,
                Node::Key(p, k) => {
                    v.push(Seg::Key(k.to_string()));
                    n = p;
                }
                Node::Index(p, i) => {
                    v.push(Seg::Index(*i));
                    n = p;
                }
            }
        }
        v.reverse();
        v
    }
}

/// What went wrong, structured (serde's error constructors are overridden to keep it).
#[derive(Clone, Debug)]
pub(super) enum Kind {
    Custom(String),
    Type { found: String, expected: String },
    Value { found: String, expected: String },
    Length { found: usize, expected: String },
    Extra { consumed: usize, found: usize },
    UnknownVariant { variant: String, expected: &'static [&'static str] },
    UnknownField { field: String, expected: &'static [&'static str] },
    MissingField(&'static str),
}

/// A deserialisation error with the key path where it happened.
#[derive(Clone, Debug)]
pub(super) struct DeError {
    pub(super) path: Option<Vec<Seg>>,
    pub(super) kind: Kind,
}

impl DeError {
    fn new(kind: Kind) -> Self {
        Self { path: None, kind }
    }

    /// Records where the error happened, unless a deeper value already did.
    fn at(mut self, node: &Node<'_>) -> Self {
        if self.path.is_none() {
            self.path = Some(node.segs());
        }
        self
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "`{}`: ", key_path(p))?;
        }
        match &self.kind {
            Kind::Custom(m) => write!(f, "{m}"),
            Kind::Type { found, expected } | Kind::Value { found, expected } => write!(f, "{found}, expected {expected}"),
            Kind::Length { found, expected } => write!(f, "{found} elements, expected {expected}"),
            Kind::Extra { consumed, found } => write!(f, "{found} elements, expected {consumed}"),
            Kind::UnknownVariant { variant, expected } => write!(f, "unknown variant `{variant}`, expected one of {expected:?}"),
            Kind::UnknownField { field, expected } => write!(f, "unknown field `{field}`, expected one of {expected:?}"),
            Kind::MissingField(m) => write!(f, "missing field `{m}`"),
        }
    }
}

impl std::error::Error for DeError {}

fn unexpected(u: Unexpected<'_>) -> String {
    match u {
        Unexpected::Float(x) => format!("floating point {}", num(x)),
        Unexpected::Str(s) => format!("string {s:?}"),
        other => other.to_string(),
    }
}

impl de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Self::new(Kind::Custom(msg.to_string()))
    }
    fn invalid_type(unexp: Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        Self::new(Kind::Type { found: unexpected(unexp), expected: exp.to_string() })
    }
    fn invalid_value(unexp: Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        Self::new(Kind::Value { found: unexpected(unexp), expected: exp.to_string() })
    }
    fn invalid_length(len: usize, exp: &dyn de::Expected) -> Self {
        Self::new(Kind::Length { found: len, expected: exp.to_string() })
    }
    fn unknown_variant(variant: &str, expected: &'static [&'static str]) -> Self {
        Self::new(Kind::UnknownVariant { variant: variant.to_string(), expected })
    }
    fn unknown_field(field: &str, expected: &'static [&'static str]) -> Self {
        Self::new(Kind::UnknownField { field: field.to_string(), expected })
    }
    fn missing_field(field: &'static str) -> Self {
        Self::new(Kind::MissingField(field))
    }
}

/// State shared by one deserialisation: extra array elements found (they do not stop it).
#[derive(Default)]
pub(super) struct Ctx {
    pub(super) extra: RefCell<Vec<DeError>>,
}

pub(super) struct ValueDe<'a> {
    pub(super) v: &'a DeValue<'a>,
    pub(super) node: &'a Node<'a>,
    pub(super) ctx: &'a Ctx,
    pub(super) hide: &'a [&'a str],
}

fn integer<'de, V: Visitor<'de>>(i: &toml::de::DeInteger<'_>, visitor: V) -> Result<V::Value, DeError> {
    let (s, r) = (i.as_str(), i.radix());
    if let Ok(x) = i64::from_str_radix(s, r) {
        visitor.visit_i64(x)
    } else if let Ok(x) = u64::from_str_radix(s, r) {
        visitor.visit_u64(x)
    } else if let Ok(x) = i128::from_str_radix(s, r) {
        visitor.visit_i128(x)
    } else if let Ok(x) = u128::from_str_radix(s, r) {
        visitor.visit_u128(x)
    } else {
        Err(de::Error::custom("an integer that fits in 64 bits (this one overflows)"))
    }
}

impl<'de> de::Deserializer<'de> for ValueDe<'_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let r = match self.v {
            DeValue::String(s) => visitor.visit_str(s),
            DeValue::Integer(i) => integer(i, visitor),
            DeValue::Float(f) => {
                // As TOML's own reader: `inf`/`nan` are numbers, an overflowing literal is not.
                match f.as_str().parse::<f64>() {
                    Ok(x) if x.is_finite() || f.as_str().contains("inf") || f.as_str().contains("nan") => visitor.visit_f64(x),
                    _ => Err(de::Error::custom("a number within ±1.8e308 (this one overflows)")),
                }
            }
            DeValue::Boolean(b) => visitor.visit_bool(*b),
            DeValue::Datetime(_) => Err(de::Error::invalid_type(Unexpected::Other("a date-time"), &visitor)),
            DeValue::Array(a) => {
                let mut seq = ArrayAccess { items: a, pos: 0, node: self.node, ctx: self.ctx };
                let v = visitor.visit_seq(&mut seq);
                if v.is_ok() && seq.pos < a.len() {
                    self.ctx.extra.borrow_mut().push(DeError::new(Kind::Extra { consumed: seq.pos, found: a.len() }).at(self.node));
                }
                v
            }
            DeValue::Table(t) => visitor.visit_map(TableAccess::new(t, self.node, self.ctx, self.hide, None)),
        };
        r.map_err(|e| e.at(self.node))
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let node = self.node;
        visitor.visit_some(self).map_err(|e| e.at(node))
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(self, _name: &'static str, visitor: V) -> Result<V::Value, DeError> {
        let node = self.node;
        visitor.visit_newtype_struct(self).map_err(|e| e.at(node))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        match self.v {
            DeValue::Table(t) if name == TAGGED => {
                visitor.visit_map(TableAccess::new(t, self.node, self.ctx, self.hide, fields.first().copied())).map_err(|e| e.at(self.node))
            }
            _ => self.deserialize_any(visitor),
        }
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let r = match self.v {
            DeValue::String(s) => visitor.visit_enum(de::value::StrDeserializer::<DeError>::new(s)),
            DeValue::Table(t) if t.len() == 1 => match t.iter().next() {
                Some((k, v)) => visitor.visit_enum(TableEnum { key: k.get_ref(), value: v.get_ref(), node: self.node, ctx: self.ctx }),
                None => Err(de::Error::invalid_type(Unexpected::Map, &visitor)),
            },
            other => Err(de::Error::invalid_type(unexpected_of(other), &visitor)),
        };
        r.map_err(|e| e.at(self.node))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf unit unit_struct
        seq tuple tuple_struct map identifier ignored_any
    }
}

fn unexpected_of<'a>(v: &'a DeValue<'_>) -> Unexpected<'a> {
    match v {
        DeValue::String(s) => Unexpected::Str(s),
        DeValue::Integer(_) => Unexpected::Other("an integer"),
        DeValue::Float(_) => Unexpected::Other("a number"),
        DeValue::Boolean(b) => Unexpected::Bool(*b),
        DeValue::Datetime(_) => Unexpected::Other("a date-time"),
        DeValue::Array(_) => Unexpected::Seq,
        DeValue::Table(_) => Unexpected::Map,
    }
}

struct ArrayAccess<'a> {
    items: &'a [Spanned<DeValue<'a>>],
    pos: usize,
    node: &'a Node<'a>,
    ctx: &'a Ctx,
}

impl<'de> de::SeqAccess<'de> for ArrayAccess<'_> {
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<Option<T::Value>, DeError> {
        let Some(item) = self.items.get(self.pos) else { return Ok(None) };
        let node = Node::Index(self.node, self.pos);
        self.pos += 1;
        seed.deserialize(ValueDe { v: item.get_ref(), node: &node, ctx: self.ctx, hide: &[] }).map(Some)
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len() - self.pos.min(self.items.len()))
    }
}

pub(super) struct TableAccess<'a> {
    entries: Vec<(&'a str, &'a DeValue<'a>)>,
    pos: usize,
    node: &'a Node<'a>,
    ctx: &'a Ctx,
}

impl<'a> TableAccess<'a> {
    /// The table's entries in key order, without `hide`, with `first` moved to the front.
    pub(super) fn new(t: &'a DeTable<'a>, node: &'a Node<'a>, ctx: &'a Ctx, hide: &[&str], first: Option<&str>) -> Self {
        let mut entries: Vec<(&'a str, &'a DeValue<'a>)> =
            t.iter().map(|(k, v)| (&**k.get_ref(), v.get_ref())).filter(|(k, _)| !hide.contains(k)).collect();
        if let Some(i) = first.and_then(|f| entries.iter().position(|(k, _)| *k == f)) {
            let e = entries.remove(i);
            entries.insert(0, e);
        }
        Self { entries, pos: 0, node, ctx }
    }
}

impl<'de> de::MapAccess<'de> for TableAccess<'_> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, DeError> {
        let Some((k, _)) = self.entries.get(self.pos) else { return Ok(None) };
        let node = Node::Key(self.node, k);
        seed.deserialize(KeyDe { key: k }).map(Some).map_err(|e| e.at(&node))
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let Some((k, v)) = self.entries.get(self.pos) else { return Err(de::Error::custom("a value after its key")) };
        self.pos += 1;
        let node = Node::Key(self.node, k);
        seed.deserialize(ValueDe { v, node: &node, ctx: self.ctx, hide: &[] })
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.entries.len() - self.pos.min(self.entries.len()))
    }
}

/// A table key, deserialised as a string (field names, variant names, map keys).
struct KeyDe<'a> {
    key: &'a str,
}

impl<'de> de::Deserializer<'de> for KeyDe<'_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_str(self.key)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct
        newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

/// An enum written as a one-entry table `{ variant = value }`.
struct TableEnum<'a> {
    key: &'a str,
    value: &'a DeValue<'a>,
    node: &'a Node<'a>,
    ctx: &'a Ctx,
}

impl<'de, 'a> de::EnumAccess<'de> for TableEnum<'a> {
    type Error = DeError;
    type Variant = Self;

    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, Self), DeError> {
        let v = seed.deserialize(KeyDe { key: self.key })?;
        Ok((v, self))
    }
}

impl<'de> de::VariantAccess<'de> for TableEnum<'_> {
    type Error = DeError;

    fn unit_variant(self) -> Result<(), DeError> {
        match self.value {
            DeValue::Table(t) if t.is_empty() => Ok(()),
            other => Err(de::Error::invalid_type(unexpected_of(other), &"an empty table")),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, DeError> {
        let node = Node::Key(self.node, self.key);
        seed.deserialize(ValueDe { v: self.value, node: &node, ctx: self.ctx, hide: &[] })
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, visitor: V) -> Result<V::Value, DeError> {
        let node = Node::Key(self.node, self.key);
        de::Deserializer::deserialize_seq(ValueDe { v: self.value, node: &node, ctx: self.ctx, hide: &[] }, visitor)
    }

    fn struct_variant<V: Visitor<'de>>(self, _fields: &'static [&'static str], visitor: V) -> Result<V::Value, DeError> {
        let node = Node::Key(self.node, self.key);
        de::Deserializer::deserialize_map(ValueDe { v: self.value, node: &node, ctx: self.ctx, hide: &[] }, visitor)
    }
}
