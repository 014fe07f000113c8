//! Input generators of the fuzz targets: numeric extremes, awkward text,
//! and mutations of valid material at three levels — bytes of a text
//! ([`Edit`]), values of a parsed TOML or JSON tree ([`TreeEdit`]), cells
//! of a delimited table ([`CsvEdit`]) — plus words of a binary file
//! ([`BinEdit`]). A strategy draws the edits as plain data; applying them
//! to a seed is deterministic, so proptest can shrink them.

use proptest::prelude::*;
use proptest::sample::select;

/// Numbers as text, chosen where parsers and range checks break.
pub const NUM_TOKENS: &[&str] = &[
    "0",
    "-0",
    "-0.0",
    "1",
    "-1",
    "0.5",
    "2",
    "1e308",
    "-1e308",
    "1e309",
    "1.7976931348623157e308",
    "1e-308",
    "5e-324",
    "2.5e-324",
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "Infinity",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775808",
    "9223372036854775807",
    "4294967295",
    "4294967296",
    "16",
    "17",
    "32",
    "33",
    "64",
    "65",
    "1e12",
    "1e13",
    "3.6e12",
    "0.001",
    "1e-9",
    "1e-12",
    "1e-300",
    "1_000",
    "0x10",
    "1.5e-1",
    ".5",
    "5.",
    "",
    " ",
    "1 2",
    "--1",
];

/// Floats chosen where range checks and arithmetic break.
pub const FLOATS: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    1e308,
    -1e308,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e-300,
    1e300,
    1e-12,
    1e-9,
    1e-6,
    1e-3,
    0.05,
    5.0,
    1e9,
    1e10,
    1e12,
    1e13,
    4e9,
    3.6e3,
];

/// Integers chosen where range checks and conversions break.
pub const INTS: &[i64] = &[
    0,
    1,
    -1,
    2,
    3,
    16,
    17,
    32,
    33,
    64,
    65,
    1 << 31,
    (1 << 32) - 1,
    1 << 32,
    1 << 53,
    i64::MAX,
    i64::MIN,
    100_000,
];

/// Short strings that confuse parsers: separators, quotes, line breaks,
/// control and non-ASCII characters, and names the formats use.
pub const WORDS: &[&str] = &[
    "",
    " ",
    "\n",
    "\r\n",
    "\r",
    "\t",
    "\0",
    "\"",
    "'",
    "\\",
    "=",
    "#",
    ",",
    ":",
    "[",
    "]",
    "{",
    "}",
    "[[plant.modes]]",
    "x1",
    "x2",
    "x0",
    "x17",
    "u",
    "x1 +",
    "sin(",
    "é",
    "µs",
    "∞",
    "😀",
    "\u{2028}",
    "\u{feff}",
    "ctrl-proc",
    "hysteresis-proc",
    "unknown",
    "none",
    "null",
    "true",
];

/// A float: an extreme, any bit pattern, or an ordinary value.
pub fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => select(FLOATS),
        2 => any::<f64>(),
        3 => -10.0..10.0f64,
    ]
}

/// A signed integer: an extreme, any, or a small one.
pub fn int() -> impl Strategy<Value = i64> {
    prop_oneof![
        3 => select(INTS),
        1 => any::<i64>(),
        3 => 0..70i64,
    ]
}

/// A 64-bit word: an extreme, the bits of an extreme float, any, or small.
pub fn word() -> impl Strategy<Value = u64> {
    prop_oneof![
        3 => select(&[
            0u64,
            1,
            2,
            3,
            4,
            7,
            16,
            17,
            4095,
            4096,
            4097,
            u32::MAX as u64,
            1 << 32,
            u64::MAX,
            u64::MAX - 1,
            u64::MAX / 2,
            1 << 63,
            1 << 40,
        ][..]),
        2 => select(FLOATS).prop_map(f64::to_bits),
        1 => any::<u64>(),
        3 => 0..64u64,
    ]
}

/// A short awkward string, or any string.
pub fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => select(WORDS).prop_map(str::to_string),
        3 => select(NUM_TOKENS).prop_map(str::to_string),
        2 => "\\PC{0,12}",
        1 => any::<String>(),
    ]
}

/// One mutation of a text's bytes (positions wrap around the length).
#[derive(Debug, Clone)]
pub enum Edit {
    /// Keep the first per-mille of the bytes.
    Truncate(u16),
    /// XOR one byte with a mask.
    Flip(u32, u8),
    /// Insert a string.
    Insert(u32, String),
    /// Delete a range.
    Delete(u32, u16),
    /// Repeat a range in place.
    Dup(u32, u16),
    /// Replace the number at or after a position by a token.
    Number(u32, &'static str),
}

/// A byte-level edit.
pub fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => (0..1000u16).prop_map(Edit::Truncate),
        2 => (any::<u32>(), 1..=255u8).prop_map(|(p, m)| Edit::Flip(p, m)),
        2 => (any::<u32>(), text()).prop_map(|(p, s)| Edit::Insert(p, s)),
        1 => (any::<u32>(), 1..64u16).prop_map(|(p, l)| Edit::Delete(p, l)),
        1 => (any::<u32>(), 1..64u16).prop_map(|(p, l)| Edit::Dup(p, l)),
        4 => (any::<u32>(), select(NUM_TOKENS)).prop_map(|(p, t)| Edit::Number(p, t)),
    ]
}

fn is_num_byte(b: u8) -> bool {
    b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'+' | b'-')
}

/// Apply byte-level edits to `seed`, in order.
pub fn apply_edits(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let len = b.len();
        let at = |p: u32| if len == 0 { 0 } else { p as usize % (len + 1) };
        match e {
            Edit::Truncate(pm) => b.truncate(len * usize::from(*pm) / 1000),
            Edit::Flip(p, m) => {
                if len > 0 {
                    b[*p as usize % len] ^= m;
                }
            }
            Edit::Insert(p, s) => {
                let i = at(*p);
                b.splice(i..i, s.bytes());
            }
            Edit::Delete(p, l) => {
                let i = at(*p);
                let j = (i + usize::from(*l)).min(len);
                b.drain(i..j);
            }
            Edit::Dup(p, l) => {
                let i = at(*p);
                let j = (i + usize::from(*l)).min(len);
                let part = b[i..j].to_vec();
                b.splice(j..j, part);
            }
            Edit::Number(p, tok) => {
                let start = at(*p);
                let Some(i) = (start..len).find(|&i| b[i].is_ascii_digit()) else {
                    continue;
                };
                let mut s = i;
                while s > 0 && is_num_byte(b[s - 1]) {
                    s -= 1;
                }
                let mut t = i;
                while t < len && is_num_byte(b[t]) {
                    t += 1;
                }
                b.splice(s..t, tok.bytes());
            }
        }
    }
    b
}

/// Bytes: random, any string, or (mostly) a seed with byte-level edits.
pub fn mutated_bytes(seeds: Vec<String>) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        1 => proptest::collection::vec(any::<u8>(), 0..512),
        1 => any::<String>().prop_map(String::into_bytes),
        8 => (select(seeds), proptest::collection::vec(edit(), 0..5))
            .prop_map(|(s, e)| apply_edits(s.as_bytes(), &e)),
    ]
}

/// A value put into a TOML or JSON tree.
#[derive(Debug, Clone)]
pub enum Leaf {
    /// A float.
    F(f64),
    /// An integer.
    I(i64),
    /// A string.
    S(String),
    /// A boolean.
    B(bool),
    /// An array of floats.
    Floats(Vec<f64>),
    /// An array of strings.
    Strings(Vec<String>),
    /// An array of (float, integer) pairs (schedule entries).
    Pairs(Vec<(f64, i64)>),
    /// An empty table or object.
    Table,
}

/// A leaf value.
pub fn leaf() -> impl Strategy<Value = Leaf> {
    prop_oneof![
        5 => float().prop_map(Leaf::F),
        4 => int().prop_map(Leaf::I),
        2 => text().prop_map(Leaf::S),
        1 => any::<bool>().prop_map(Leaf::B),
        2 => proptest::collection::vec(float(), 0..40).prop_map(Leaf::Floats),
        1 => proptest::collection::vec(text(), 0..6).prop_map(Leaf::Strings),
        1 => proptest::collection::vec((float(), int()), 0..8).prop_map(Leaf::Pairs),
        1 => Just(Leaf::Table),
    ]
}

/// What a [`TreeEdit`] does at the node it reaches.
#[derive(Debug, Clone)]
pub enum TreeOp {
    /// Replace the node.
    Set(Leaf),
    /// Remove it from its table or array.
    Remove,
    /// Add a key to the table reached (an unknown key, mostly).
    AddKey(String, Leaf),
    /// Grow the array reached to this length by repeating its elements.
    Grow(u8),
    /// Put the node inside a one-element array.
    Wrap,
}

/// A mutation of a parsed tree: child indices from the root (each taken
/// modulo the number of children), then an operation.
#[derive(Debug, Clone)]
pub struct TreeEdit {
    /// The path, as child indices.
    pub path: Vec<u16>,
    /// The operation at its end.
    pub op: TreeOp,
}

/// A tree-level edit.
pub fn tree_edit() -> impl Strategy<Value = TreeEdit> {
    let key = prop_oneof![
        3 => select(&["foo", "x", "dt", "seed", "kind", "f", "period", "n", "rate_scale"][..])
            .prop_map(str::to_string),
        1 => text(),
    ];
    let op = prop_oneof![
        6 => leaf().prop_map(TreeOp::Set),
        2 => Just(TreeOp::Remove),
        1 => (key, leaf()).prop_map(|(k, l)| TreeOp::AddKey(k, l)),
        2 => prop_oneof![0..40u8, Just(65u8), Just(200u8)].prop_map(TreeOp::Grow),
        1 => Just(TreeOp::Wrap),
    ];
    (proptest::collection::vec(any::<u16>(), 0..5), op).prop_map(|(path, op)| TreeEdit { path, op })
}

/// A parsed TOML or JSON tree, as [`TreeEdit`]s see it. Its leaves are
/// the value types' own conversions (a non-finite float, which JSON
/// cannot hold, becomes null there).
trait Tree:
    Clone + From<f64> + From<i64> + for<'a> From<&'a str> + From<bool> + From<Vec<Self>>
{
    fn empty_table() -> Self;
    /// The key of child `i` (modulo the number of keys) of a non-empty
    /// table; `None` for anything else.
    fn key_at(&self, i: u16) -> Option<String>;
    fn get_mut(&mut self, k: &str) -> Option<&mut Self>;
    fn remove(&mut self, k: &str) -> Option<Self>;
    /// Inserts into a table; does nothing to anything else.
    fn insert(&mut self, k: String, v: Self);
    fn array_mut(&mut self) -> Option<&mut Vec<Self>>;

    fn leaf(l: &Leaf) -> Self {
        match l {
            Leaf::F(f) => Self::from(*f),
            Leaf::I(i) => Self::from(*i),
            Leaf::S(s) => Self::from(s.as_str()),
            Leaf::B(b) => Self::from(*b),
            Leaf::Floats(v) => Self::from(v.iter().map(|&f| Self::from(f)).collect::<Vec<_>>()),
            Leaf::Strings(v) => {
                Self::from(v.iter().map(|s| Self::from(s.as_str())).collect::<Vec<_>>())
            }
            Leaf::Pairs(v) => Self::from(
                v.iter()
                    .map(|&(t, m)| Self::from(vec![Self::from(t), Self::from(m)]))
                    .collect::<Vec<_>>(),
            ),
            Leaf::Table => Self::empty_table(),
        }
    }
}

/// The table methods of [`Tree`], alike for both value types but for
/// their table type and the names of its accessors.
macro_rules! impl_tree {
    ($value:ty, $map:ty, $table:ident, $table_mut:ident) => {
        impl Tree for $value {
            fn empty_table() -> Self {
                <$map>::new().into()
            }
            fn key_at(&self, i: u16) -> Option<String> {
                let t = self.$table().filter(|t| !t.is_empty())?;
                t.keys().nth(usize::from(i) % t.len()).cloned()
            }
            fn get_mut(&mut self, k: &str) -> Option<&mut Self> {
                self.$table_mut()?.get_mut(k)
            }
            fn remove(&mut self, k: &str) -> Option<Self> {
                self.$table_mut()?.remove(k)
            }
            fn insert(&mut self, k: String, v: Self) {
                if let Some(t) = self.$table_mut() {
                    t.insert(k, v);
                }
            }
            fn array_mut(&mut self) -> Option<&mut Vec<Self>> {
                self.as_array_mut()
            }
        }
    };
}

impl_tree!(toml::Value, toml::Table, as_table, as_table_mut);
impl_tree!(serde_json::Value, serde_json::Map<String, serde_json::Value>, as_object, as_object_mut);

/// Follow `path` from `v` and do `op` there.
fn apply<T: Tree>(v: &mut T, path: &[u16], op: &TreeOp) {
    let Some((&first, rest)) = path.split_first() else {
        match op {
            TreeOp::AddKey(k, l) => v.insert(k.clone(), T::leaf(l)),
            TreeOp::Set(l) => *v = T::leaf(l),
            _ => {}
        }
        return;
    };
    if let Some(k) = v.key_at(first) {
        if rest.is_empty() {
            match op {
                TreeOp::Remove => {
                    v.remove(&k);
                }
                TreeOp::Wrap => {
                    if let Some(c) = v.remove(&k) {
                        v.insert(k, T::from(vec![c]));
                    }
                }
                _ => {
                    if let Some(c) = v.get_mut(&k) {
                        node(c, op);
                    }
                }
            }
        } else if let Some(c) = v.get_mut(&k) {
            apply(c, rest, op);
        }
        return;
    }
    if let Some(a) = v.array_mut().filter(|a| !a.is_empty()) {
        let i = usize::from(first) % a.len();
        if rest.is_empty() {
            match op {
                TreeOp::Remove => {
                    a.remove(i);
                }
                TreeOp::Wrap => {
                    let c = a[i].clone();
                    a[i] = T::from(vec![c]);
                }
                _ => node(&mut a[i], op),
            }
        } else {
            apply(&mut a[i], rest, op);
        }
        return;
    }
    node(v, op);
}

/// Do `op` at node `v` itself.
fn node<T: Tree>(v: &mut T, op: &TreeOp) {
    match op {
        TreeOp::Set(l) => *v = T::leaf(l),
        TreeOp::AddKey(k, l) => v.insert(k.clone(), T::leaf(l)),
        TreeOp::Grow(n) => {
            if let Some(a) = v.array_mut().filter(|a| !a.is_empty()) {
                let base = a.clone();
                let n = usize::from(*n);
                a.truncate(n);
                while a.len() < n {
                    let next = base[a.len() % base.len()].clone();
                    a.push(next);
                }
            }
        }
        _ => {}
    }
}

/// A TOML text with tree-level edits (the seed itself if it does not
/// parse or the result does not serialise).
pub fn toml_edited(seed: &str, edits: &[TreeEdit]) -> String {
    let Ok(mut v) = seed.parse::<toml::Table>().map(toml::Value::Table) else {
        return seed.to_string();
    };
    for e in edits {
        apply(&mut v, &e.path, &e.op);
    }
    toml::to_string(&v).unwrap_or_else(|_| seed.to_string())
}

/// A JSON text with tree-level edits (the seed itself if it does not parse).
pub fn json_edited(seed: &str, edits: &[TreeEdit]) -> String {
    let Ok(mut v) = serde_json::from_str::<serde_json::Value>(seed) else {
        return seed.to_string();
    };
    for e in edits {
        apply(&mut v, &e.path, &e.op);
    }
    serde_json::to_string_pretty(&v).unwrap_or_else(|_| seed.to_string())
}

/// A mutation of a delimited table (rows are lines; indices wrap).
#[derive(Debug, Clone)]
pub enum CsvEdit {
    /// Replace one cell.
    Cell(u16, u16, String),
    /// Remove one cell (the row gets shorter).
    DropCell(u16, u16),
    /// Insert one cell.
    AddCell(u16, u16, String),
    /// Repeat a row after itself.
    DupRow(u16),
    /// Remove a row.
    DelRow(u16),
    /// Swap two rows.
    SwapRows(u16, u16),
    /// Add this many copies of the last row (a longer table).
    Extend(u16),
}

/// A cell-level edit.
pub fn csv_edit() -> impl Strategy<Value = CsvEdit> {
    let cell = prop_oneof![
        4 => select(NUM_TOKENS).prop_map(str::to_string),
        2 => text(),
        1 => word().prop_map(|w| w.to_string()),
    ];
    prop_oneof![
        6 => (any::<u16>(), any::<u16>(), cell.clone()).prop_map(|(r, c, s)| CsvEdit::Cell(r, c, s)),
        1 => (any::<u16>(), any::<u16>()).prop_map(|(r, c)| CsvEdit::DropCell(r, c)),
        1 => (any::<u16>(), any::<u16>(), cell).prop_map(|(r, c, s)| CsvEdit::AddCell(r, c, s)),
        1 => any::<u16>().prop_map(CsvEdit::DupRow),
        1 => any::<u16>().prop_map(CsvEdit::DelRow),
        1 => (any::<u16>(), any::<u16>()).prop_map(|(a, b)| CsvEdit::SwapRows(a, b)),
        1 => (0..200u16).prop_map(CsvEdit::Extend),
    ]
}

/// Apply cell-level edits to a table whose cells are separated by `sep`.
pub fn csv_edited(seed: &str, sep: char, edits: &[CsvEdit]) -> String {
    let mut rows: Vec<Vec<String>> = seed
        .lines()
        .map(|l| l.split(sep).map(str::to_string).collect())
        .collect();
    for e in edits {
        if rows.is_empty() {
            break;
        }
        let len = rows.len();
        let r = |i: u16| usize::from(i) % len;
        match e {
            CsvEdit::Cell(i, j, s) => {
                let row = &mut rows[r(*i)];
                if !row.is_empty() {
                    let j = usize::from(*j) % row.len();
                    row[j] = s.clone();
                }
            }
            CsvEdit::DropCell(i, j) => {
                let row = &mut rows[r(*i)];
                if !row.is_empty() {
                    let j = usize::from(*j) % row.len();
                    row.remove(j);
                }
            }
            CsvEdit::AddCell(i, j, s) => {
                let row = &mut rows[r(*i)];
                let j = usize::from(*j) % (row.len() + 1);
                row.insert(j, s.clone());
            }
            CsvEdit::DupRow(i) => {
                let i = r(*i);
                let row = rows[i].clone();
                rows.insert(i + 1, row);
            }
            CsvEdit::DelRow(i) => {
                let i = r(*i);
                rows.remove(i);
            }
            CsvEdit::SwapRows(a, b) => {
                let (a, b) = (r(*a), r(*b));
                rows.swap(a, b);
            }
            CsvEdit::Extend(k) => {
                if let Some(last) = rows.last().cloned() {
                    rows.extend(std::iter::repeat_n(last, usize::from(*k)));
                }
            }
        }
    }
    let mut out = String::new();
    for row in &rows {
        out.push_str(&row.join(&sep.to_string()));
        out.push('\n');
    }
    out
}

/// A mutation of a binary file.
#[derive(Debug, Clone)]
pub enum BinEdit {
    /// Overwrite the 8-byte word at this index (wraps around the length).
    Word(u32, u64),
    /// Overwrite a field of the record's header ([`HEADER_FIELDS`]).
    Header(u8, u64),
    /// Keep the first bytes (modulo the length + 1).
    Truncate(u32),
    /// Append bytes.
    Extend(u16, u8),
    /// XOR one byte.
    Flip(u32, u8),
}

/// (offset, width in bytes) of the fields of `record.bin`'s header: magic,
/// version, n, slot width, mode, steps, dt, dt [ns], seed, fingerprint,
/// rate scale, period, capacity, committed, allocated, finished, t0,
/// name length, and the first bytes of the name.
pub const HEADER_FIELDS: &[(usize, usize)] = &[
    (0, 8),
    (8, 4),
    (12, 4),
    (16, 4),
    (20, 4),
    (24, 8),
    (32, 8),
    (40, 8),
    (48, 8),
    (56, 8),
    (64, 8),
    (72, 8),
    (80, 8),
    (88, 8),
    (96, 8),
    (104, 8),
    (112, 8),
    (120, 4),
    (128, 8),
];

/// A binary edit; header fields are the likeliest.
pub fn bin_edit() -> impl Strategy<Value = BinEdit> {
    prop_oneof![
        4 => (any::<u8>(), word()).prop_map(|(f, w)| BinEdit::Header(f, w)),
        4 => (any::<u32>(), word()).prop_map(|(i, w)| BinEdit::Word(i, w)),
        1 => any::<u32>().prop_map(BinEdit::Truncate),
        1 => (0..5000u16, any::<u8>()).prop_map(|(n, b)| BinEdit::Extend(n, b)),
        2 => (any::<u32>(), 1..=255u8).prop_map(|(p, m)| BinEdit::Flip(p, m)),
    ]
}

/// Apply binary edits (native-endian words, as the record is written).
pub fn bin_edited(seed: &[u8], edits: &[BinEdit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let len = b.len();
        match e {
            BinEdit::Word(i, w) => {
                let words = len / 8;
                if words > 0 {
                    let o = (*i as usize % words) * 8;
                    b[o..o + 8].copy_from_slice(&w.to_ne_bytes());
                }
            }
            BinEdit::Header(f, w) => {
                let (o, width) = HEADER_FIELDS[usize::from(*f) % HEADER_FIELDS.len()];
                if o + width <= len {
                    b[o..o + width].copy_from_slice(&w.to_ne_bytes()[..width]);
                }
            }
            BinEdit::Truncate(p) => b.truncate(*p as usize % (len + 1)),
            BinEdit::Extend(n, byte) => b.extend(std::iter::repeat_n(*byte, usize::from(*n))),
            BinEdit::Flip(p, m) => {
                if len > 0 {
                    b[*p as usize % len] ^= m;
                }
            }
        }
    }
    b
}
