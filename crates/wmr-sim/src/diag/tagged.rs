//! Internally tagged enums (`kind = "…"`): serde's derive for them buffers the table and loses
//! the key path (and the array-length check) inside, so they are declared with the
//! crate-private `tagged_enum!` macro, which reads `kind` first and deserialises the variant's
//! fields straight from the document ([`deserialize_tagged`], and [`deserialize_tagged_or`] for
//! kinds a registry, not the schema, knows).

use serde::de::{self, DeserializeSeed, IntoDeserializer, Visitor};
use std::fmt;

/// The struct name [`deserialize_tagged`] asks for: the document's deserializer
/// (`de::ValueDe`) then yields `kind` first.
pub(super) const TAGGED: &str = "$wmr::diag::tagged";
const TAG: &str = "kind";

/// Deserialises an internally tagged enum — a table with `kind = "variant"` and the variant's
/// fields — into `T`, the same enum derived *externally* tagged (what `tagged_enum!`
/// generates). With [`Document`](super::Document)'s deserializer the table yields `kind` first
/// and the fields are read straight from the document, so key paths, spans and the array-length
/// check carry through; any other deserializer (`toml::from_str`, `toml::Value::try_into`) gets
/// the same result, with messages that stop at the entry.
pub fn deserialize_tagged<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: de::Deserializer<'de>,
    T: de::Deserialize<'de>,
{
    d.deserialize_struct(TAGGED, &[TAG], TaggedVisitor(std::marker::PhantomData))
}

struct TaggedVisitor<T>(std::marker::PhantomData<T>);

impl<'de, T: de::Deserialize<'de>> Visitor<'de> for TaggedVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a table with `{TAG}`")
    }

    fn visit_map<M: de::MapAccess<'de>>(self, map: M) -> Result<T, M::Error> {
        match visit_tagged::<M, T, Never>(map, false)? {
            Ok(t) => Ok(t),
            Err((_, never)) => match never {},
        }
    }
}

/// Never deserialised: the "other kinds" of a closed tagged enum.
enum Never {}

impl<'de> de::Deserialize<'de> for Never {
    fn deserialize<D: de::Deserializer<'de>>(_: D) -> Result<Self, D::Error> {
        Err(de::Error::custom("no other kind"))
    }
}

/// Like [`deserialize_tagged`], but a `kind` that is not one of `T`'s variants is not an error:
/// the entry's other keys are deserialised as `U` instead and returned with the kind
/// (`Err((kind, u))`), key paths and spans carrying through as for `T`. This is how scenario
/// files name controller kinds that a registry, not the schema, knows (`kind = "my_mpc"`).
pub fn deserialize_tagged_or<'de, D, T, U>(d: D) -> Result<Result<T, (String, U)>, D::Error>
where
    D: de::Deserializer<'de>,
    T: de::Deserialize<'de>,
    U: de::Deserialize<'de>,
{
    struct Open<T, U>(std::marker::PhantomData<(T, U)>);
    impl<'de, T: de::Deserialize<'de>, U: de::Deserialize<'de>> Visitor<'de> for Open<T, U> {
        type Value = Result<T, (String, U)>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "a table with `{TAG}`")
        }
        fn visit_map<M: de::MapAccess<'de>>(self, map: M) -> Result<Self::Value, M::Error> {
            visit_tagged::<M, T, U>(map, true)
        }
    }
    d.deserialize_struct(TAGGED, &[TAG], Open::<T, U>(std::marker::PhantomData))
}

/// The body of both tagged visitors: reads `kind`, then the variant's fields as `T` (a kind
/// among `T`'s variants) or, when `open`, the other keys as `U`.
fn visit_tagged<'de, M, T, U>(mut map: M, open: bool) -> Result<Result<T, (String, U)>, M::Error>
where
    M: de::MapAccess<'de>,
    T: de::Deserialize<'de>,
    U: de::Deserialize<'de>,
{
    let mut rest = toml::Table::new();
    let mut kind = None;
    let variants = variants_of::<T>();
    let seed_variants: &'static [&'static str] = if open { &[] } else { variants };
    while let Some(key) = map.next_key::<String>()? {
        if key == TAG && kind.is_none() {
            // Checked here, as the value of `kind`, so an unknown one is reported at its key.
            let k: String = map.next_value_seed(KindSeed(seed_variants))?;
            if rest.is_empty() {
                // `kind` first: the remaining fields stream through the same map.
                if variants.contains(&k.as_str()) {
                    return T::deserialize(TaggedEnum { kind: k, map }).map(Ok);
                }
                return U::deserialize(de::value::MapAccessDeserializer::new(map)).map(|u| Err((k, u)));
            }
            kind = Some(k);
        } else {
            let v: toml::Value = map.next_value()?;
            rest.insert(key, v);
        }
    }
    let Some(kind) = kind else { return Err(de::Error::missing_field(TAG)) };
    // Another deserializer gave `kind` after other keys: the fields were buffered.
    if !variants.contains(&kind.as_str()) {
        return U::deserialize(toml::Value::Table(rest)).map(|u| Err((kind, u))).map_err(|e| de::Error::custom(e.message().trim()));
    }
    let mut outer = toml::Table::new();
    outer.insert(kind, toml::Value::Table(rest));
    T::deserialize(toml::Value::Table(outer)).map(Ok).map_err(|e| de::Error::custom(e.message().trim()))
}

/// The variant names of an enum `T` (what its derived `Deserialize` passes to
/// `deserialize_enum`), found by asking it to deserialise from a deserializer that only
/// records them.
fn variants_of<'de, T: de::Deserialize<'de>>() -> &'static [&'static str] {
    struct Probe<'a>(&'a std::cell::Cell<&'static [&'static str]>);
    impl<'de> de::Deserializer<'de> for Probe<'_> {
        type Error = de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Self::Error> {
            Err(de::Error::custom("probe"))
        }
        fn deserialize_enum<V: Visitor<'de>>(
            self,
            _name: &'static str,
            variants: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Self::Error> {
            self.0.set(variants);
            Err(de::Error::custom("probe"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct
            newtype_struct seq tuple tuple_struct map struct identifier ignored_any
        }
    }
    let cell = std::cell::Cell::new(&[][..]);
    let _ = T::deserialize(Probe(&cell));
    cell.get()
}

/// The value of `kind`: a string naming one of `variants` (none listed: any string).
struct KindSeed(&'static [&'static str]);

impl<'de> DeserializeSeed<'de> for KindSeed {
    type Value = String;

    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<String, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for KindSeed {
    type Value = String;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the name of a kind")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<String, E> {
        if self.0.is_empty() || self.0.contains(&v) {
            Ok(v.to_string())
        } else {
            Err(E::unknown_variant(v, self.0))
        }
    }
}

/// `kind` and the rest of the entry's map, as an externally tagged enum.
struct TaggedEnum<M> {
    kind: String,
    map: M,
}

impl<'de, M: de::MapAccess<'de>> de::Deserializer<'de> for TaggedEnum<M> {
    type Error = M::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, M::Error> {
        visitor.visit_enum(self)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct
        newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

impl<'de, M: de::MapAccess<'de>> de::EnumAccess<'de> for TaggedEnum<M> {
    type Error = M::Error;
    type Variant = TaggedVariant<M>;

    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, TaggedVariant<M>), M::Error> {
        let v = seed.deserialize(<String as IntoDeserializer<'de, M::Error>>::into_deserializer(self.kind))?;
        Ok((v, TaggedVariant(self.map)))
    }
}

struct TaggedVariant<M>(M);

impl<'de, M: de::MapAccess<'de>> de::VariantAccess<'de> for TaggedVariant<M> {
    type Error = M::Error;

    fn unit_variant(mut self) -> Result<(), M::Error> {
        match self.0.next_key::<String>()? {
            None => Ok(()),
            Some(k) => Err(de::Error::unknown_field(&k, &[])),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, M::Error> {
        seed.deserialize(de::value::MapAccessDeserializer::new(self.0))
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, _visitor: V) -> Result<V::Value, M::Error> {
        Err(de::Error::custom("a table of named keys"))
    }

    fn struct_variant<V: Visitor<'de>>(self, _fields: &'static [&'static str], visitor: V) -> Result<V::Value, M::Error> {
        visitor.visit_map(self.0)
    }
}

/// Declares an enum stored as a table with `kind = "variant"` (serde's internally tagged
/// representation, `#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]`)
/// whose `Deserialize` keeps key paths inside the variant (see [`deserialize_tagged`]).
///
/// Write the enum as usual inside the macro, deriving `Serialize` (not `Deserialize`) with the
/// container attribute `#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]`
/// and only struct variants; field attributes (`default`, `skip_serializing_if`, docs) apply
/// to both directions (no `rename` on a variant: its kind is its name in snake case). The macro
/// also derives a private externally tagged copy of the enum for the fields and converts it.
///
/// The kinds are named once, by the variants: the macro also generates
///
/// - `pub const KINDS: &'static [&'static str]`, every variant's `kind` as files write it
///   (serde's `snake_case` of the variant's name: `TorqueStep` → `"torque_step"`), in
///   declaration order — what a test or a message lists ("one of …"), and what
///   `crates/wmr-sim/tests/kinds_documented.rs` checks `docs/scenarios.md` against;
/// - `pub(crate) fn tagged_kind(&self) -> &'static str`, the entry's own `kind` (its variant's
///   entry of `KINDS`), for the enum's `kind()` to return without naming the kinds again.
///
/// `crates/wmr-sim/tests/kinds_documented.rs` also checks that `KINDS` is exactly the list of
/// names the derived `Deserialize` accepts (what an unknown `kind` is told to choose from).
macro_rules! tagged_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $(
                $(#[$vmeta:meta])*
                $variant:ident {
                    $(
                        $(#[$fmeta:meta])*
                        $field:ident : $fty:ty
                    ),* $(,)?
                }
            ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $name {
            $(
                $(#[$vmeta])*
                $variant {
                    $(
                        $(#[$fmeta])*
                        $field: $fty,
                    )*
                },
            )*
        }

        // One private externally tagged copy of the enum, for both entry points.
        const _: () = {
            #[derive(::serde::Deserialize)]
            #[serde(rename_all = "snake_case", deny_unknown_fields)]
            enum Shadow {
                $(
                    $(#[$vmeta])*
                    $variant {
                        $(
                            $(#[$fmeta])*
                            $field: $fty,
                        )*
                    },
                )*
            }

            impl From<Shadow> for $name {
                fn from(shadow: Shadow) -> Self {
                    match shadow {
                        $( Shadow::$variant { $($field),* } => $name::$variant { $($field),* }, )*
                    }
                }
            }

            impl<'de> ::serde::Deserialize<'de> for $name {
                fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> ::core::result::Result<Self, D::Error> {
                    $crate::diag::deserialize_tagged::<D, Shadow>(d).map(Self::from)
                }
            }

            /// The length of `name` in snake case: one `_` before every inner capital.
            const fn snake_len(name: &str) -> usize {
                let b = name.as_bytes();
                let (mut n, mut i) = (b.len(), 1);
                while i < b.len() {
                    if b[i].is_ascii_uppercase() {
                        n += 1;
                    }
                    i += 1;
                }
                n
            }

            /// `name` in snake case, as serde's `rename_all = "snake_case"` spells a variant.
            const fn snake<const N: usize>(name: &str) -> [u8; N] {
                let b = name.as_bytes();
                let mut out = [0u8; N];
                let (mut i, mut j) = (0, 0);
                while i < b.len() {
                    if i > 0 && b[i].is_ascii_uppercase() {
                        out[j] = b'_';
                        j += 1;
                    }
                    out[j] = b[i].to_ascii_lowercase();
                    j += 1;
                    i += 1;
                }
                out
            }

            /// The variants, numbered in declaration order (their index in `KINDS`).
            #[allow(dead_code)]
            enum Index {
                $( $variant, )*
            }

            impl $name {
                /// Every `kind` as files write it, one per variant, in declaration order.
                pub const KINDS: &'static [&'static str] = &[$({
                    const NAME: [u8; snake_len(stringify!($variant))] = snake(stringify!($variant));
                    match ::core::str::from_utf8(&NAME) {
                        Ok(name) => name,
                        Err(_) => panic!("a variant name that is not ASCII"),
                    }
                }),*];

                /// The entry's `kind` as files write it (its variant's entry of `KINDS`).
                #[allow(dead_code)]
                pub(crate) fn tagged_kind(&self) -> &'static str {
                    Self::KINDS[match self {
                        $( $name::$variant { .. } => Index::$variant as usize, )*
                    }]
                }

                /// Deserialises an entry whose `kind` may also name something other than a
                /// variant (see [`deserialize_tagged_or`](crate::diag::deserialize_tagged_or)).
                #[allow(dead_code)]
                pub(crate) fn deserialize_or<'de, D, U>(d: D) -> ::core::result::Result<::core::result::Result<Self, (String, U)>, D::Error>
                where
                    D: ::serde::Deserializer<'de>,
                    U: ::serde::Deserialize<'de>,
                {
                    Ok($crate::diag::deserialize_tagged_or::<D, Shadow, U>(d)?.map(Self::from))
                }
            }
        };
    };
}
pub(crate) use tagged_enum;
