//! A small pickle virtual machine: enough of the protocol (0–5 opcodes that
//! `torch.save` and NumPy emit) to read dicts of tensors, arrays, strings and
//! numbers without running any code. Unknown callables become inert
//! [`Value::Object`]s; nothing is ever executed.

use std::collections::HashMap;

/// A value on the pickle stack.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `None`.
    None,
    /// A bool.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A string.
    Str(String),
    /// Bytes.
    Bytes(Vec<u8>),
    /// A list.
    List(Vec<Value>),
    /// A tuple.
    Tuple(Vec<Value>),
    /// A dict (in insertion order).
    Dict(Vec<(Value, Value)>),
    /// A global reference `module.name`.
    Global(String, String),
    /// A persistent id (torch storages).
    Persistent(Box<Value>),
    /// A call of a callable with arguments, kept inert, with any BUILD state.
    Object {
        /// The callable.
        callable: Box<Value>,
        /// Its arguments.
        args: Box<Value>,
        /// State set by BUILD.
        state: Option<Box<Value>>,
    },
}

/// Errors of the pickle reader.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PickleError {
    /// The stream ended early.
    #[error("pickle stream ends early at byte {0}")]
    Truncated(usize),
    /// An opcode this reader does not know.
    #[error("unsupported pickle opcode 0x{0:02x} at byte {1}")]
    Opcode(u8, usize),
    /// The stack did not hold what an opcode needs.
    #[error("malformed pickle at byte {0}: {1}")]
    Malformed(usize, String),
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], PickleError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|e| *e <= self.data.len())
            .ok_or(PickleError::Truncated(self.pos))?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, PickleError> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, PickleError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Result<u32, PickleError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self) -> Result<u64, PickleError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    fn line(&mut self) -> Result<String, PickleError> {
        let start = self.pos;
        while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
            self.pos += 1;
        }
        if self.pos >= self.data.len() {
            return Err(PickleError::Truncated(start));
        }
        let s = String::from_utf8_lossy(&self.data[start..self.pos]).into_owned();
        self.pos += 1;
        Ok(s)
    }
}

/// The items pushed since a MARK at depth `mark`, or `None` when the stack
/// has since been popped below it (a malformed file).
fn after_mark(stack: &mut Vec<Value>, mark: usize) -> Option<Vec<Value>> {
    (mark <= stack.len()).then(|| stack.split_off(mark))
}

/// Unpickles `data` into a [`Value`].
pub fn unpickle(data: &[u8]) -> Result<Value, PickleError> {
    let mut r = Reader { data, pos: 0 };
    let mut stack: Vec<Value> = Vec::new();
    let mut marks: Vec<usize> = Vec::new();
    let mut memo: HashMap<u64, Value> = HashMap::new();
    let bad = |pos: usize, m: &str| PickleError::Malformed(pos, m.to_string());
    loop {
        let at = r.pos;
        let op = r.u8()?;
        match op {
            0x80 => {
                r.u8()?;
            }
            0x95 => {
                r.u64()?;
            }
            b'.' => {
                return stack
                    .pop()
                    .ok_or_else(|| bad(at, "STOP with an empty stack"))
            }
            b'(' => marks.push(stack.len()),
            b'}' => stack.push(Value::Dict(Vec::new())),
            b']' => stack.push(Value::List(Vec::new())),
            b')' => stack.push(Value::Tuple(Vec::new())),
            b'N' => stack.push(Value::None),
            0x88 => stack.push(Value::Bool(true)),
            0x89 => stack.push(Value::Bool(false)),
            b'K' => stack.push(Value::Int(r.u8()? as i64)),
            b'M' => stack.push(Value::Int(r.u16()? as i64)),
            b'J' => stack.push(Value::Int(r.u32()? as i32 as i64)),
            0x8a => {
                let n = r.u8()? as usize;
                let b = r.take(n)?;
                let mut v: i64 = 0;
                for (i, byte) in b.iter().enumerate().take(8) {
                    v |= (*byte as i64) << (8 * i);
                }
                if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                    v -= 1i64 << (8 * n);
                }
                stack.push(Value::Int(v));
            }
            b'G' => {
                let b = r.take(8)?;
                let mut a = [0u8; 8];
                a.copy_from_slice(b);
                stack.push(Value::Float(f64::from_be_bytes(a)));
            }
            b'X' => {
                let n = r.u32()? as usize;
                stack.push(Value::Str(String::from_utf8_lossy(r.take(n)?).into_owned()));
            }
            0x8c => {
                let n = r.u8()? as usize;
                stack.push(Value::Str(String::from_utf8_lossy(r.take(n)?).into_owned()));
            }
            0x8d => {
                let n = r.u64()? as usize;
                stack.push(Value::Str(String::from_utf8_lossy(r.take(n)?).into_owned()));
            }
            b'B' => {
                let n = r.u32()? as usize;
                stack.push(Value::Bytes(r.take(n)?.to_vec()));
            }
            b'C' => {
                let n = r.u8()? as usize;
                stack.push(Value::Bytes(r.take(n)?.to_vec()));
            }
            0x8e => {
                let n = r.u64()? as usize;
                stack.push(Value::Bytes(r.take(n)?.to_vec()));
            }
            b'q' => {
                let k = r.u8()? as u64;
                memo.insert(
                    k,
                    stack
                        .last()
                        .cloned()
                        .ok_or_else(|| bad(at, "BINPUT on empty stack"))?,
                );
            }
            b'r' => {
                let k = r.u32()? as u64;
                memo.insert(
                    k,
                    stack
                        .last()
                        .cloned()
                        .ok_or_else(|| bad(at, "LONG_BINPUT on empty stack"))?,
                );
            }
            0x94 => {
                let k = memo.len() as u64;
                memo.insert(
                    k,
                    stack
                        .last()
                        .cloned()
                        .ok_or_else(|| bad(at, "MEMOIZE on empty stack"))?,
                );
            }
            b'h' => {
                let k = r.u8()? as u64;
                stack.push(
                    memo.get(&k)
                        .cloned()
                        .ok_or_else(|| bad(at, "BINGET of unknown memo"))?,
                );
            }
            b'j' => {
                let k = r.u32()? as u64;
                stack.push(
                    memo.get(&k)
                        .cloned()
                        .ok_or_else(|| bad(at, "LONG_BINGET of unknown memo"))?,
                );
            }
            b'c' => {
                let module = r.line()?;
                let name = r.line()?;
                stack.push(Value::Global(module, name));
            }
            0x93 => {
                let name = stack.pop();
                let module = stack.pop();
                match (module, name) {
                    (Some(Value::Str(m)), Some(Value::Str(n))) => stack.push(Value::Global(m, n)),
                    _ => return Err(bad(at, "STACK_GLOBAL needs two strings")),
                }
            }
            b't' => {
                let m = marks.pop().ok_or_else(|| bad(at, "TUPLE without MARK"))?;
                let items =
                    after_mark(&mut stack, m).ok_or_else(|| bad(at, "TUPLE below its MARK"))?;
                stack.push(Value::Tuple(items));
            }
            0x85..=0x87 => {
                let n = (op - 0x84) as usize;
                if stack.len() < n {
                    return Err(bad(at, "TUPLEn on a short stack"));
                }
                let items = stack.split_off(stack.len() - n);
                stack.push(Value::Tuple(items));
            }
            b'a' => {
                let v = stack
                    .pop()
                    .ok_or_else(|| bad(at, "APPEND on empty stack"))?;
                match stack.last_mut() {
                    Some(Value::List(l)) => l.push(v),
                    _ => return Err(bad(at, "APPEND to a non-list")),
                }
            }
            b'e' => {
                let m = marks.pop().ok_or_else(|| bad(at, "APPENDS without MARK"))?;
                let items =
                    after_mark(&mut stack, m).ok_or_else(|| bad(at, "APPENDS below its MARK"))?;
                match stack.last_mut() {
                    Some(Value::List(l)) => l.extend(items),
                    _ => return Err(bad(at, "APPENDS to a non-list")),
                }
            }
            b's' => {
                let v = stack
                    .pop()
                    .ok_or_else(|| bad(at, "SETITEM on empty stack"))?;
                let k = stack
                    .pop()
                    .ok_or_else(|| bad(at, "SETITEM on empty stack"))?;
                match stack.last_mut() {
                    Some(Value::Dict(d)) => d.push((k, v)),
                    _ => return Err(bad(at, "SETITEM to a non-dict")),
                }
            }
            b'u' => {
                let m = marks
                    .pop()
                    .ok_or_else(|| bad(at, "SETITEMS without MARK"))?;
                let items =
                    after_mark(&mut stack, m).ok_or_else(|| bad(at, "SETITEMS below its MARK"))?;
                if !items.len().is_multiple_of(2) {
                    return Err(bad(at, "SETITEMS with an odd number of items"));
                }
                match stack.last_mut() {
                    Some(Value::Dict(d)) => {
                        let mut it = items.into_iter();
                        while let (Some(k), Some(v)) = (it.next(), it.next()) {
                            d.push((k, v));
                        }
                    }
                    _ => return Err(bad(at, "SETITEMS to a non-dict")),
                }
            }
            b'Q' => {
                let pid = stack
                    .pop()
                    .ok_or_else(|| bad(at, "BINPERSID on empty stack"))?;
                stack.push(Value::Persistent(Box::new(pid)));
            }
            b'R' | 0x81 => {
                let args = stack
                    .pop()
                    .ok_or_else(|| bad(at, "REDUCE on empty stack"))?;
                let callable = stack
                    .pop()
                    .ok_or_else(|| bad(at, "REDUCE on empty stack"))?;
                stack.push(reduce(callable, args));
            }
            b'b' => {
                let state = stack.pop().ok_or_else(|| bad(at, "BUILD on empty stack"))?;
                match stack.last_mut() {
                    Some(Value::Object { state: s, .. }) => *s = Some(Box::new(state)),
                    Some(_) => {}
                    None => return Err(bad(at, "BUILD on empty stack")),
                }
            }
            b'0' => {
                stack.pop();
            }
            _ => return Err(PickleError::Opcode(op, at)),
        }
    }
}

/// Applies the few callables whose result is plain data; everything else stays inert.
fn reduce(callable: Value, args: Value) -> Value {
    if let Value::Global(m, n) = &callable {
        if m == "collections" && n == "OrderedDict" {
            return Value::Dict(Vec::new());
        }
        // Protocol-2 bytes: `_codecs.encode(text, 'latin1')` (NumPy array data).
        if m == "_codecs" && n == "encode" {
            if let Some([Value::Str(text), Value::Str(enc)]) = args.items() {
                if enc == "latin1" || enc == "latin-1" {
                    return Value::Bytes(text.chars().map(|c| c as u32 as u8).collect());
                }
            }
        }
    }
    Value::Object {
        callable: Box::new(callable),
        args: Box::new(args),
        state: None,
    }
}

impl Value {
    /// Looks up a string key in a dict.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Dict(d) => d
                .iter()
                .find(|(k, _)| matches!(k, Value::Str(s) if s == key))
                .map(|(_, v)| v),
            _ => None,
        }
    }

    /// The items of a tuple or list.
    pub fn items(&self) -> Option<&[Value]> {
        match self {
            Value::Tuple(v) | Value::List(v) => Some(v),
            _ => None,
        }
    }

    /// An integer value.
    pub fn as_int(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            Value::Bool(b) => Some(*b as i64),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mark_popped_away_is_an_error_not_a_panic() {
        // NONE, MARK, NONE, POP, POP (now below the mark), TUPLE, STOP.
        for op in [b't', b'e', b'u'] {
            let data = [b'N', b'(', b'N', b'0', b'0', op, b'.'];
            assert!(unpickle(&data).is_err(), "opcode {}", op as char);
        }
    }

    #[test]
    fn reads_a_protocol_2_dict() {
        // pickle.dumps({'a': 1, 'b': [1.5, 'x'], 'c': (True, None)}, protocol=2)
        let data: &[u8] = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01K\x01X\x01\x00\x00\x00bq\x02]q\x03(G?\xf8\x00\x00\x00\x00\x00\x00X\x01\x00\x00\x00xq\x04eX\x01\x00\x00\x00cq\x05\x88N\x86q\x06u.";
        let v = unpickle(data).unwrap();
        assert_eq!(v.get("a"), Some(&Value::Int(1)));
        assert_eq!(
            v.get("b"),
            Some(&Value::List(vec![
                Value::Float(1.5),
                Value::Str("x".into())
            ]))
        );
        assert_eq!(
            v.get("c"),
            Some(&Value::Tuple(vec![Value::Bool(true), Value::None]))
        );
    }

    #[test]
    fn rejects_garbage_without_panicking() {
        assert!(unpickle(b"").is_err());
        assert!(unpickle(b"\x80\x02}q\x00(X\xff\xff\xff\x7f").is_err());
        assert!(matches!(
            unpickle(b"\x80\x02\xff"),
            Err(PickleError::Opcode(0xff, 2))
        ));
        assert!(unpickle(b"u.").is_err());
    }
}
