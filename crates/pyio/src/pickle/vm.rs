//! A pickle virtual machine for the protocol 2-5 opcodes that numpy, torch and chumpy/SMPL pickles use.
//!
//! Nothing is executed: GLOBAL, REDUCE, BUILD and NEWOBJ become nodes of a value tree that callers
//! interpret. Objects live in an arena while loading so that in-place mutations (BUILD, APPEND,
//! SETITEMS) are seen through every memo reference, exactly as in Python; the arena is then turned into
//! an owned [`PyValue`] tree.

use std::collections::BTreeMap;

use super::value::PyValue;
use crate::error::{Origin, PyIoError, Result};

/// Deeper trees (or reference cycles) are refused instead of overflowing the Rust stack.
const MAX_DEPTH: usize = 200;

type Id = usize;

/// A value under construction; containers refer to other arena slots so they can be mutated in place.
#[derive(Debug, Clone)]
enum Node {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    Tuple(Vec<Id>),
    List(Vec<Id>),
    Dict(Vec<(Id, Id)>),
    Global { module: String, name: String },
    Reduce { callable: Id, args: Id },
    Build { object: Id, state: Id },
    NewObj { class: Id, args: Id },
    PersistentId(Id),
}

impl Node {
    fn kind(&self) -> &'static str {
        match self {
            Self::None => "None",
            Self::Bool(_) => "bool",
            Self::Int(_) => "int",
            Self::Float(_) => "float",
            Self::Str(_) => "str",
            Self::Bytes(_) => "bytes",
            Self::Tuple(_) => "tuple",
            Self::List(_) => "list",
            Self::Dict(_) => "dict",
            Self::Global { .. } => "global",
            Self::Reduce { .. } => "reduced object",
            Self::Build { .. } => "built object",
            Self::NewObj { .. } => "new object",
            Self::PersistentId(_) => "persistent id",
        }
    }
}

/// Caps the size of the tree built from a pickle. Memo references are copied into the tree, so a small
/// hostile pickle could otherwise expand exponentially; callers also charge materialised tensors here.
pub(crate) struct Budget {
    left: u64,
    limit: u64,
}

impl Budget {
    /// Allows four times the input size (plus a little slack for tiny inputs).
    pub(crate) fn for_input(input_len: usize) -> Self {
        let limit = (input_len as u64).saturating_mul(4).saturating_add(1 << 16);
        Self { left: limit, limit }
    }

    pub(crate) fn spend(&mut self, amount: u64, origin: &Origin) -> Result<()> {
        self.left = self
            .left
            .checked_sub(amount)
            .ok_or_else(|| PyIoError::Value {
                origin: origin.clone(),
                what: "decoded size".into(),
                expected: format!("at most {} bytes (4x the input)", self.limit),
                found: "more (shared references or views expand beyond that)".into(),
            })?;
        Ok(())
    }
}

/// Turns each finished node (children already resolved) into its final value, e.g. a numpy array.
pub(crate) type Resolver<'a> = dyn FnMut(PyValue, &mut Budget) -> Result<PyValue> + 'a;

/// Runs the pickle in `data` and returns its value, passing every node through `resolve` bottom-up.
pub(crate) fn load(
    data: &[u8],
    origin: &Origin,
    budget: &mut Budget,
    resolve: &mut Resolver<'_>,
) -> Result<PyValue> {
    let mut machine = Machine {
        data,
        pos: 0,
        origin,
        heap: Vec::new(),
        stack: Vec::new(),
        marks: Vec::new(),
        memo: BTreeMap::new(),
    };
    let root = machine.run()?;
    machine.materialize(root, 0, budget, resolve)
}

struct Machine<'a> {
    data: &'a [u8],
    pos: usize,
    origin: &'a Origin,
    heap: Vec<Node>,
    stack: Vec<Id>,
    /// Stack heights at each MARK.
    marks: Vec<usize>,
    memo: BTreeMap<u64, Id>,
}

impl<'a> Machine<'a> {
    fn error(
        &self,
        offset: usize,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> PyIoError {
        PyIoError::Pickle {
            origin: self.origin.clone(),
            offset: offset as u64,
            expected: expected.into(),
            found: found.into(),
        }
    }

    fn take(&mut self, len: u64, what: &'static str) -> Result<&'a [u8]> {
        let available = self.data.len() - self.pos;
        if len > available as u64 {
            return Err(PyIoError::Truncated {
                origin: self.origin.clone(),
                what,
                offset: self.pos as u64,
                needed: len,
                available: available as u64,
            });
        }
        let bytes = &self.data[self.pos..self.pos + len as usize];
        self.pos += len as usize;
        Ok(bytes)
    }

    fn uint(&mut self, size: u64, what: &'static str) -> Result<u64> {
        Ok(self
            .take(size, what)?
            .iter()
            .rev()
            .fold(0u64, |acc, &b| (acc << 8) | u64::from(b)))
    }

    fn line(&mut self, at: usize) -> Result<String> {
        let rest = &self.data[self.pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| self.error(at, "a newline-terminated name", "the end of the data"))?;
        self.pos += end + 1;
        Ok(rest[..end].iter().map(|&b| char::from(b)).collect())
    }

    fn alloc(&mut self, node: Node) -> Id {
        self.heap.push(node);
        self.heap.len() - 1
    }

    fn push(&mut self, node: Node) {
        let id = self.alloc(node);
        self.stack.push(id);
    }

    fn floor(&self) -> usize {
        self.marks.last().copied().unwrap_or(0)
    }

    fn pop(&mut self, at: usize) -> Result<Id> {
        if self.stack.len() <= self.floor() {
            return Err(self.error(
                at,
                "a value on the stack",
                "an empty stack (or only a MARK)",
            ));
        }
        self.stack
            .pop()
            .ok_or_else(|| self.error(at, "a value on the stack", "an empty stack"))
    }

    fn top(&self, at: usize) -> Result<Id> {
        match self.stack.last() {
            Some(&id) if self.stack.len() > self.floor() => Ok(id),
            _ => Err(self.error(
                at,
                "a value on the stack",
                "an empty stack (or only a MARK)",
            )),
        }
    }

    fn pop_mark(&mut self, at: usize) -> Result<Vec<Id>> {
        let mark = self
            .marks
            .pop()
            .ok_or_else(|| self.error(at, "a MARK on the stack", "no MARK"))?;
        Ok(self.stack.split_off(mark))
    }

    fn str_of(&self, id: Id, at: usize, what: &str) -> Result<String> {
        match &self.heap[id] {
            Node::Str(s) => Ok(s.clone()),
            other => Err(self.error(at, format!("{what} as a str"), other.kind())),
        }
    }

    fn utf8(&mut self, len: u64, at: usize) -> Result<Node> {
        let bytes = self.take(len, "pickled str")?;
        let text =
            std::str::from_utf8(bytes).map_err(|e| self.error(at, "UTF-8 text", e.to_string()))?;
        Ok(Node::Str(text.to_string()))
    }

    /// Python 2 `str` is bytes; decoding it as latin-1 is lossless (and is what numpy expects for raw data).
    fn latin1(&mut self, len: u64) -> Result<Node> {
        Ok(Node::Str(
            self.take(len, "pickled py2 str")?
                .iter()
                .map(|&b| char::from(b))
                .collect(),
        ))
    }

    fn long(&mut self, len: u64, at: usize) -> Result<Node> {
        let bytes = self.take(len, "pickled long")?;
        // Two's complement little-endian; anything beyond 64 bits (after sign extension) is refused.
        let negative = bytes.last().is_some_and(|&b| b & 0x80 != 0);
        let fill = if negative { 0xff } else { 0 };
        if bytes.len() > 8 && bytes[8..].iter().any(|&b| b != fill) {
            return Err(self.error(
                at,
                "an integer that fits in 64 bits",
                format!("a {}-byte integer", bytes.len()),
            ));
        }
        let mut buf = [fill; 8];
        let used = bytes.len().min(8);
        buf[..used].copy_from_slice(&bytes[..used]);
        let value = i64::from_le_bytes(buf);
        if (value < 0) != negative {
            return Err(self.error(at, "an integer that fits in 64 bits", "a larger integer"));
        }
        Ok(Node::Int(value))
    }

    fn memo_get(&self, key: u64, at: usize) -> Result<Id> {
        self.memo.get(&key).copied().ok_or_else(|| {
            self.error(
                at,
                "a memo key stored earlier",
                format!("unknown key {key}"),
            )
        })
    }

    fn memo_put(&mut self, key: u64, at: usize) -> Result<()> {
        let top = self.top(at)?;
        self.memo.insert(key, top);
        Ok(())
    }

    fn run(&mut self) -> Result<Id> {
        loop {
            let at = self.pos;
            let op = self.take(1, "pickle opcode (the pickle has no STOP)")?[0];
            match op {
                b'\x80' => {
                    let version = self.uint(1, "PROTO")?;
                    if version > 5 {
                        return Err(self.error(
                            at,
                            "pickle protocol 0 to 5",
                            format!("protocol {version}"),
                        ));
                    }
                }
                b'\x95' => {
                    // FRAME only announces how many bytes follow; the opcodes inside are read as usual.
                    let len = self.uint(8, "FRAME")?;
                    let available = (self.data.len() - self.pos) as u64;
                    if len > available {
                        return Err(PyIoError::Truncated {
                            origin: self.origin.clone(),
                            what: "pickle frame",
                            offset: at as u64,
                            needed: len,
                            available,
                        });
                    }
                }
                b'.' => return self.pop(at),
                b'(' => self.marks.push(self.stack.len()),
                b'0' => {
                    if self.stack.len() > self.floor() {
                        self.stack.pop();
                    } else {
                        self.pop_mark(at)?;
                    }
                }
                b'1' => {
                    self.pop_mark(at)?;
                }
                b'2' => {
                    let top = self.top(at)?;
                    self.stack.push(top);
                }
                b'N' => self.push(Node::None),
                b'\x88' => self.push(Node::Bool(true)),
                b'\x89' => self.push(Node::Bool(false)),
                b'J' => {
                    let v = self.uint(4, "BININT")? as u32 as i32;
                    self.push(Node::Int(i64::from(v)));
                }
                b'K' => {
                    let v = self.uint(1, "BININT1")?;
                    self.push(Node::Int(v as i64));
                }
                b'M' => {
                    let v = self.uint(2, "BININT2")?;
                    self.push(Node::Int(v as i64));
                }
                b'\x8a' => {
                    let len = self.uint(1, "LONG1")?;
                    let node = self.long(len, at)?;
                    self.push(node);
                }
                b'\x8b' => {
                    let len = self.uint(4, "LONG4")? as u32 as i32;
                    let len = u64::try_from(len).map_err(|_| {
                        self.error(at, "a non-negative LONG4 length", len.to_string())
                    })?;
                    let node = self.long(len, at)?;
                    self.push(node);
                }
                b'G' => {
                    let mut bytes = [0u8; 8];
                    bytes.copy_from_slice(self.take(8, "BINFLOAT")?);
                    self.push(Node::Float(f64::from_be_bytes(bytes)));
                }
                b'\x8c' => {
                    let len = self.uint(1, "SHORT_BINUNICODE")?;
                    let node = self.utf8(len, at)?;
                    self.push(node);
                }
                b'X' => {
                    let len = self.uint(4, "BINUNICODE")?;
                    let node = self.utf8(len, at)?;
                    self.push(node);
                }
                b'\x8d' => {
                    let len = self.uint(8, "BINUNICODE8")?;
                    let node = self.utf8(len, at)?;
                    self.push(node);
                }
                b'U' => {
                    let len = self.uint(1, "SHORT_BINSTRING")?;
                    let node = self.latin1(len)?;
                    self.push(node);
                }
                b'T' => {
                    let len = self.uint(4, "BINSTRING")? as u32 as i32;
                    let len = u64::try_from(len).map_err(|_| {
                        self.error(at, "a non-negative BINSTRING length", len.to_string())
                    })?;
                    let node = self.latin1(len)?;
                    self.push(node);
                }
                b'C' | b'B' | b'\x8e' | b'\x96' => {
                    let size = match op {
                        b'C' => 1,
                        b'B' => 4,
                        _ => 8,
                    };
                    let len = self.uint(size, "bytes length")?;
                    let bytes = self.take(len, "pickled bytes")?.to_vec();
                    self.push(Node::Bytes(bytes));
                }
                b')' => self.push(Node::Tuple(Vec::new())),
                b'\x85' | b'\x86' | b'\x87' => {
                    let count = usize::from(op - b'\x84');
                    if self.stack.len() < self.floor() + count {
                        return Err(self.error(
                            at,
                            format!("{count} values for a tuple"),
                            "fewer on the stack",
                        ));
                    }
                    let items = self.stack.split_off(self.stack.len() - count);
                    self.push(Node::Tuple(items));
                }
                b't' => {
                    let items = self.pop_mark(at)?;
                    self.push(Node::Tuple(items));
                }
                b']' => self.push(Node::List(Vec::new())),
                b'l' => {
                    let items = self.pop_mark(at)?;
                    self.push(Node::List(items));
                }
                b'a' | b'e' => {
                    let items = if op == b'a' {
                        vec![self.pop(at)?]
                    } else {
                        self.pop_mark(at)?
                    };
                    let target = self.top(at)?;
                    let found = self.heap[target].kind();
                    match &mut self.heap[target] {
                        Node::List(list) => list.extend(items),
                        _ => return Err(self.error(at, "a list to append to", found)),
                    }
                }
                b'}' => self.push(Node::Dict(Vec::new())),
                b'd' => {
                    let items = self.pop_mark(at)?;
                    let pairs = self.pairs(items, at)?;
                    self.push(Node::Dict(pairs));
                }
                b's' | b'u' => {
                    let items = if op == b's' {
                        let value = self.pop(at)?;
                        let key = self.pop(at)?;
                        vec![key, value]
                    } else {
                        self.pop_mark(at)?
                    };
                    let pairs = self.pairs(items, at)?;
                    let target = self.top(at)?;
                    let found = self.heap[target].kind();
                    match &mut self.heap[target] {
                        Node::Dict(dict) => dict.extend(pairs),
                        _ => return Err(self.error(at, "a dict to set items on", found)),
                    }
                }
                b'c' => {
                    let module = self.line(at)?;
                    let name = self.line(at)?;
                    self.push(Node::Global { module, name });
                }
                b'\x93' => {
                    let name = self.pop(at)?;
                    let module = self.pop(at)?;
                    let (module, name) = (
                        self.str_of(module, at, "STACK_GLOBAL module")?,
                        self.str_of(name, at, "STACK_GLOBAL name")?,
                    );
                    self.push(Node::Global { module, name });
                }
                b'R' => {
                    let args = self.pop(at)?;
                    let callable = self.pop(at)?;
                    let node = self.reduce(callable, args);
                    self.push(node);
                }
                b'b' => {
                    let state = self.pop(at)?;
                    let object = self.top(at)?;
                    // Mutate in place so memo references to `object` see the built value.
                    let unbuilt = std::mem::replace(&mut self.heap[object], Node::None);
                    let moved = self.alloc(unbuilt);
                    self.heap[object] = Node::Build {
                        object: moved,
                        state,
                    };
                }
                b'\x81' => {
                    let args = self.pop(at)?;
                    let class = self.pop(at)?;
                    self.push(Node::NewObj { class, args });
                }
                b'\x92' => {
                    let kwargs = self.pop(at)?;
                    let args = self.pop(at)?;
                    let class = self.pop(at)?;
                    if !matches!(&self.heap[kwargs], Node::Dict(d) if d.is_empty()) {
                        return Err(self.error(
                            at,
                            "NEWOBJ_EX without keyword arguments",
                            self.heap[kwargs].kind(),
                        ));
                    }
                    self.push(Node::NewObj { class, args });
                }
                b'q' => {
                    let key = self.uint(1, "BINPUT")?;
                    self.memo_put(key, at)?;
                }
                b'r' => {
                    let key = self.uint(4, "LONG_BINPUT")?;
                    self.memo_put(key, at)?;
                }
                b'\x94' => {
                    let key = self.memo.len() as u64;
                    self.memo_put(key, at)?;
                }
                b'h' => {
                    let key = self.uint(1, "BINGET")?;
                    let id = self.memo_get(key, at)?;
                    self.stack.push(id);
                }
                b'j' => {
                    let key = self.uint(4, "LONG_BINGET")?;
                    let id = self.memo_get(key, at)?;
                    self.stack.push(id);
                }
                b'Q' => {
                    let pid = self.pop(at)?;
                    self.push(Node::PersistentId(pid));
                }
                _ => {
                    return Err(PyIoError::UnsupportedOpcode {
                        origin: self.origin.clone(),
                        opcode: op,
                        name: opcode_name(op),
                        offset: at as u64,
                    });
                }
            }
        }
    }

    fn pairs(&self, items: Vec<Id>, at: usize) -> Result<Vec<(Id, Id)>> {
        if !items.len().is_multiple_of(2) {
            return Err(self.error(
                at,
                "an even number of keys and values",
                format!("{} items", items.len()),
            ));
        }
        Ok(items.chunks_exact(2).map(|kv| (kv[0], kv[1])).collect())
    }

    /// `collections.OrderedDict()` is the one callable evaluated while loading: torch fills it with
    /// SETITEMS afterwards, and an ordered dict is exactly what [`PyValue::Dict`] is.
    fn reduce(&self, callable: Id, args: Id) -> Node {
        let is_ordered_dict = matches!(&self.heap[callable], Node::Global { module, name } if module == "collections" && name == "OrderedDict");
        if is_ordered_dict && matches!(&self.heap[args], Node::Tuple(a) if a.is_empty()) {
            Node::Dict(Vec::new())
        } else {
            Node::Reduce { callable, args }
        }
    }

    fn materialize(
        &self,
        id: Id,
        depth: usize,
        budget: &mut Budget,
        resolve: &mut Resolver<'_>,
    ) -> Result<PyValue> {
        if depth > MAX_DEPTH {
            return Err(PyIoError::Value {
                origin: self.origin.clone(),
                what: "pickled value".into(),
                expected: format!("nesting at most {MAX_DEPTH} deep and no reference cycles"),
                found: "deeper nesting".into(),
            });
        }
        let mut child = |id: Id| self.materialize(id, depth + 1, budget, resolve);
        let node = &self.heap[id];
        let value = match node {
            Node::None => PyValue::None,
            Node::Bool(b) => PyValue::Bool(*b),
            Node::Int(i) => PyValue::Int(*i),
            Node::Float(f) => PyValue::Float(*f),
            Node::Str(s) => PyValue::Str(s.clone()),
            Node::Bytes(b) => PyValue::Bytes(b.clone()),
            Node::Tuple(items) => {
                PyValue::Tuple(items.iter().map(|&i| child(i)).collect::<Result<_>>()?)
            }
            Node::List(items) => {
                PyValue::List(items.iter().map(|&i| child(i)).collect::<Result<_>>()?)
            }
            Node::Dict(pairs) => PyValue::Dict(
                pairs
                    .iter()
                    .map(|&(k, v)| Ok((child(k)?, child(v)?)))
                    .collect::<Result<_>>()?,
            ),
            Node::Global { module, name } => PyValue::Global {
                module: module.clone(),
                name: name.clone(),
            },
            Node::Reduce { callable, args } => PyValue::Reduce {
                callable: Box::new(child(*callable)?),
                args: Box::new(child(*args)?),
            },
            Node::Build { object, state } => PyValue::Build {
                object: Box::new(child(*object)?),
                state: Box::new(child(*state)?),
            },
            Node::NewObj { class, args } => PyValue::NewObj {
                class: Box::new(child(*class)?),
                args: Box::new(child(*args)?),
            },
            Node::PersistentId(pid) => PyValue::PersistentId(Box::new(child(*pid)?)),
        };
        let payload = match node {
            Node::Str(s) => s.len(),
            Node::Bytes(b) => b.len(),
            _ => 0,
        };
        budget.spend(payload as u64 + size_of::<PyValue>() as u64, self.origin)?;
        resolve(value, budget)
    }
}

/// Names for every opcode of protocols 0-5, so unsupported ones can be reported by name.
fn opcode_name(op: u8) -> &'static str {
    match op {
        b'I' => "INT",
        b'L' => "LONG",
        b'F' => "FLOAT",
        b'S' => "STRING",
        b'V' => "UNICODE",
        b'P' => "PERSID",
        b'p' => "PUT",
        b'g' => "GET",
        b'i' => "INST",
        b'o' => "OBJ",
        b'\x82' => "EXT1",
        b'\x83' => "EXT2",
        b'\x84' => "EXT4",
        b'\x8f' => "EMPTY_SET",
        b'\x90' => "ADDITEMS",
        b'\x91' => "FROZENSET",
        b'\x97' => "NEXT_BUFFER",
        b'\x98' => "READONLY_BUFFER",
        _ => "unknown",
    }
}
