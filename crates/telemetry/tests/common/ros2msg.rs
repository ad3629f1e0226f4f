//! A small schema-driven CDR decoder: parses `ros2msg` schema text (top-level definition plus
//! `MSG:` blocks) and decodes a message generically, so tests check every channel against the
//! schema text actually registered in the file rather than against our own decoders.

use std::collections::HashMap;

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i64),
    UInt(u64),
    Float(f64),
    Str(String),
    Array(Vec<Value>),
    Struct(Vec<(String, Value)>),
}

impl Value {
    /// Field of a struct by name.
    pub fn field(&self, name: &str) -> &Value {
        match self {
            Value::Struct(fields) => {
                &fields
                    .iter()
                    .find(|(n, _)| n == name)
                    .unwrap_or_else(|| panic!("no field {name}"))
                    .1
            }
            other => panic!("not a struct: {other:?}"),
        }
    }
    pub fn as_f64(&self) -> f64 {
        match self {
            Value::Float(v) => *v,
            other => panic!("not a float: {other:?}"),
        }
    }
    pub fn as_u64(&self) -> u64 {
        match self {
            Value::UInt(v) => *v,
            other => panic!("not unsigned: {other:?}"),
        }
    }
    pub fn as_str(&self) -> &str {
        match self {
            Value::Str(s) => s,
            other => panic!("not a string: {other:?}"),
        }
    }
    pub fn as_array(&self) -> &[Value] {
        match self {
            Value::Array(v) => v,
            other => panic!("not an array: {other:?}"),
        }
    }
}

#[derive(Clone, Debug)]
enum Len {
    Scalar,
    Fixed(usize),
    Unbounded,
}

#[derive(Clone, Debug)]
struct Field {
    ty: String,
    len: Len,
    name: String,
}

/// Parsed definitions, keyed by `pkg/Type` (the `msg/` part removed).
#[derive(Debug)]
pub struct Schema {
    root: Vec<Field>,
    types: HashMap<String, Vec<Field>>,
    package: String,
}

fn short(name: &str) -> String {
    name.replace("/msg/", "/")
}

fn parse_fields(block: &str) -> Vec<Field> {
    let mut fields = Vec::new();
    for line in block.lines() {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() || line.starts_with("MSG:") {
            continue;
        }
        let mut parts = line.split_whitespace();
        let ty = parts.next().unwrap();
        let name = parts.next().unwrap_or_else(|| panic!("bad line {line:?}"));
        if name.contains('=') || parts.clone().next().is_some_and(|p| p.starts_with('=')) {
            continue; // constant
        }
        let (base, len) = match ty.find('[') {
            None => (ty.to_owned(), Len::Scalar),
            Some(i) => {
                let inner = &ty[i + 1..ty.len() - 1];
                let len = if inner.is_empty() {
                    Len::Unbounded
                } else if let Some(bound) = inner.strip_prefix("<=") {
                    let _ = bound;
                    Len::Unbounded
                } else {
                    Len::Fixed(inner.parse().unwrap())
                };
                (ty[..i].to_owned(), len)
            }
        };
        fields.push(Field {
            ty: base,
            len,
            name: name.to_owned(),
        });
    }
    fields
}

impl Schema {
    pub fn parse(schema_name: &str, text: &str) -> Self {
        let sep = format!("{}\n", "=".repeat(80));
        let mut blocks = text.split(sep.as_str());
        let root = parse_fields(blocks.next().unwrap());
        let mut types = HashMap::new();
        for block in blocks {
            let first = block.lines().next().unwrap();
            let name = first.strip_prefix("MSG: ").expect("MSG: line");
            types.insert(short(name.trim()), parse_fields(block));
        }
        let package = schema_name.split('/').next().unwrap().to_owned();
        Schema {
            root,
            types,
            package,
        }
    }

    /// Decodes `bytes` (with encapsulation header); panics on any mismatch, including bytes
    /// left over.
    pub fn decode(&self, bytes: &[u8]) -> Value {
        assert_eq!(&bytes[..2], &[0, 1], "little-endian CDR header");
        let mut c = Cursor {
            data: &bytes[4..],
            pos: 0,
        };
        let v = self.decode_struct(&self.root, &mut c, &self.package);
        assert_eq!(c.pos, c.data.len(), "trailing bytes");
        v
    }

    fn decode_struct(&self, fields: &[Field], c: &mut Cursor<'_>, pkg: &str) -> Value {
        let mut out = Vec::new();
        for f in fields {
            let v = match f.len {
                Len::Scalar => self.decode_one(&f.ty, c, pkg),
                Len::Fixed(n) => {
                    Value::Array((0..n).map(|_| self.decode_one(&f.ty, c, pkg)).collect())
                }
                Len::Unbounded => {
                    let n = c.u32() as usize;
                    assert!(n <= c.data.len(), "absurd count");
                    Value::Array((0..n).map(|_| self.decode_one(&f.ty, c, pkg)).collect())
                }
            };
            out.push((f.name.clone(), v));
        }
        Value::Struct(out)
    }

    fn decode_one(&self, ty: &str, c: &mut Cursor<'_>, pkg: &str) -> Value {
        match ty {
            "bool" => Value::Bool(c.take(1, 1)[0] != 0),
            "byte" | "uint8" | "char" => Value::UInt(u64::from(c.take(1, 1)[0])),
            "int8" => Value::Int(i64::from(c.take(1, 1)[0] as i8)),
            "uint16" => Value::UInt(u64::from(u16::from_le_bytes(
                c.take(2, 2).try_into().unwrap(),
            ))),
            "int16" => Value::Int(i64::from(i16::from_le_bytes(
                c.take(2, 2).try_into().unwrap(),
            ))),
            "uint32" => Value::UInt(u64::from(c.u32())),
            "int32" => Value::Int(i64::from(i32::from_le_bytes(
                c.take(4, 4).try_into().unwrap(),
            ))),
            "uint64" => Value::UInt(u64::from_le_bytes(c.take(8, 8).try_into().unwrap())),
            "int64" => Value::Int(i64::from_le_bytes(c.take(8, 8).try_into().unwrap())),
            "float32" => Value::Float(f64::from(f32::from_le_bytes(
                c.take(4, 4).try_into().unwrap(),
            ))),
            "float64" => Value::Float(f64::from_le_bytes(c.take(8, 8).try_into().unwrap())),
            "string" => {
                let n = c.u32() as usize;
                let bytes = c.take(n, 1);
                assert_eq!(bytes.last(), Some(&0), "string NUL");
                Value::Str(String::from_utf8(bytes[..n - 1].to_vec()).unwrap())
            }
            nested => {
                let key = if nested.contains('/') {
                    short(nested)
                } else if nested == "Header" {
                    "std_msgs/Header".to_owned()
                } else {
                    format!("{pkg}/{nested}")
                };
                let fields = self
                    .types
                    .get(&key)
                    .unwrap_or_else(|| panic!("type {key} not defined in the schema"));
                let nested_pkg = key.split('/').next().unwrap().to_owned();
                self.decode_struct(fields, c, &nested_pkg)
            }
        }
    }
}

struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize, align: usize) -> &[u8] {
        self.pos = self.pos.div_ceil(align) * align;
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        s
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4, 4).try_into().unwrap())
    }
}
