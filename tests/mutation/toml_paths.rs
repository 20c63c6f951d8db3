//! Key paths (`uavs[0].params.mass[1]`) into a TOML document.
use toml::Value;

pub fn floats(x: &[f64]) -> Value {
    Value::Array(x.iter().map(|&f| Value::Float(f)).collect())
}

/// `a.b[2].c` → `["a", "b", "[2]", "c"]`.
pub fn segments(path: &str) -> Vec<String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if !name.is_empty() {
            out.push(name.to_string());
        }
        for idx in rest.split_inclusive(']') {
            out.push(idx.to_string());
        }
    }
    out
}

fn index(seg: &str) -> Option<usize> {
    seg.strip_prefix('[')?.strip_suffix(']')?.parse().ok()
}

pub fn get<'a>(v: &'a Value, path: &str) -> &'a Value {
    segments(path).iter().fold(v, |v, s| match index(s) {
        Some(i) => &v[i],
        None => &v[s.as_str()],
    })
}

/// Set `path` (tables created as needed).
pub fn set(v: &mut Value, path: &str, new: Value) {
    let segs = segments(path);
    let (last, init) = segs.split_last().unwrap();
    let mut cur = v;
    for s in init {
        cur = match index(s) {
            Some(i) => &mut cur.as_array_mut().unwrap()[i],
            None => cur
                .as_table_mut()
                .unwrap()
                .entry(s.clone())
                .or_insert_with(|| Value::Table(Default::default())),
        };
    }
    match index(last) {
        Some(i) => cur.as_array_mut().unwrap()[i] = new,
        None => {
            cur.as_table_mut().unwrap().insert(last.clone(), new);
        }
    }
}

/// The key path of every number under `v` (array elements one by one).
pub fn numeric_paths(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Integer(_) | Value::Float(_) => out.push(prefix.to_string()),
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                numeric_paths(x, &format!("{prefix}[{i}]"), out);
            }
        }
        Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                numeric_paths(x, &p, out);
            }
        }
        _ => {}
    }
}
