//! Reading the firmware ELF with `arm-none-eabi-nm` and `arm-none-eabi-objdump`: function
//! sizes, instructions, direct calls, and stack frames from the prologues.
//!
//! Stack frames are found statically: every instruction of a function that moves `sp` down
//! (`push`, `stmdb sp!`, `vpush`, `sub sp, #imm`) is added up, which is exact for the
//! single-prologue functions the compiler emits here and an over-estimate otherwise. The
//! depth of a function is its frame plus the deepest of its direct callees; an indirect
//! call or an `sp` adjustment by a register makes the analysis fail rather than guess.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// One function of the image.
#[derive(Clone, Debug, Default)]
pub struct Function {
    pub addr: u64,
    /// Bytes, from the symbol table.
    pub size: u64,
    /// Instructions in the body (literal-pool words excluded).
    pub instructions: u64,
    /// Functions it calls or tail-calls directly.
    pub calls: BTreeSet<String>,
    /// Bytes its prologue(s) take from the stack.
    pub frame: u64,
    /// What the analysis could not follow (indirect calls, `sp` moved by a register).
    pub unknown: Vec<String>,
}

/// The functions of an ELF, by symbol name (mangled, as in the symbol table).
#[derive(Clone, Debug, Default)]
pub struct Image {
    pub functions: BTreeMap<String, Function>,
    /// Every symbol name of the image (functions and data).
    pub symbols: BTreeSet<String>,
    /// `(text, data, bss)` of `arm-none-eabi-size`.
    pub sections: (u64, u64, u64),
}

fn output(tool: &Path, args: &[&str], elf: &Path) -> String {
    let out = Command::new(tool)
        .args(args)
        .arg(elf)
        .output()
        .unwrap_or_else(|e| panic!("{} runs: {e}", tool.display()));
    assert!(out.status.success(), "{} {args:?} failed", tool.display());
    String::from_utf8_lossy(&out.stdout).into_owned()
}

impl Image {
    /// Reads `elf` with the given `nm`, `objdump` and `size`.
    pub fn load(nm: &Path, objdump: &Path, size: &Path, elf: &Path) -> Image {
        let mut image = Image::default();
        for line in output(nm, &["-S"], elf).lines() {
            let f: Vec<&str> = line.split_whitespace().collect();
            match f.as_slice() {
                [addr, size, kind, name] => {
                    image.symbols.insert(name.to_string());
                    if kind.eq_ignore_ascii_case("t") {
                        let parse = |s: &str| u64::from_str_radix(s, 16).unwrap_or(0);
                        let func = image.functions.entry(name.to_string()).or_default();
                        func.addr = parse(addr);
                        func.size = parse(size);
                    }
                }
                [_, _, name] | [_, name] => {
                    image.symbols.insert(name.to_string());
                }
                _ => {}
            }
        }
        let sizes = output(size, &["-B"], elf);
        if let Some(line) = sizes.lines().nth(1) {
            let n: Vec<u64> = line
                .split_whitespace()
                .take(3)
                .filter_map(|s| s.parse().ok())
                .collect();
            if let [text, data, bss] = n.as_slice() {
                image.sections = (*text, *data, *bss);
            }
        }
        let dis = output(objdump, &["-d", "--no-show-raw-insn"], elf);
        let mut current: Option<String> = None;
        // Literal-pool words by address, registers loaded from the pool in the current
        // function, and `blx rN` through such a register (a constant callee).
        let mut words: BTreeMap<u64, u64> = BTreeMap::new();
        let mut loaded: BTreeMap<String, u64> = BTreeMap::new();
        let mut indirect: Vec<(String, u64, String)> = Vec::new();
        for line in dis.lines() {
            if let Some(name) = header(line) {
                current = Some(name.to_string());
                loaded.clear();
                image.functions.entry(name.to_string()).or_default();
                continue;
            }
            let (Some(name), Some(insn)) = (&current, instruction(line)) else {
                continue;
            };
            let Insn {
                addr,
                mnemonic,
                operands,
                comment,
            } = insn;
            if mnemonic == ".word" {
                if let Ok(v) = u64::from_str_radix(operands.trim_start_matches("0x"), 16) {
                    words.insert(addr, v);
                }
                continue;
            }
            if mnemonic.starts_with('.') {
                continue; // other data in a literal pool
            }
            let Some(func) = image.functions.get_mut(name) else {
                continue;
            };
            if func.size > 0 && addr >= func.addr + func.size {
                continue; // alignment padding after the symbol, decoded as code
            }
            func.instructions += 1;
            let first = operands.split(',').next().unwrap_or("").trim().to_string();
            if let Some(target) = branch_target(mnemonic, operands) {
                if target != name.as_str() {
                    func.calls.insert(target.to_string());
                }
            } else if matches!(mnemonic, "blx" | "bx") && operands != "lr" {
                match loaded.get(operands) {
                    Some(&lit) => {
                        indirect.push((name.clone(), lit, format!("{mnemonic} {operands}")))
                    }
                    None => func.unknown.push(format!("{mnemonic} {operands}")),
                }
            } else if let Some(lit) = literal_load(mnemonic, operands, comment) {
                loaded.insert(first.clone(), lit);
            } else {
                // Most instructions write their first operand: forget what it held.
                loaded.remove(&first);
            }
            match stack_bytes(mnemonic, operands) {
                Ok(n) => func.frame += n,
                Err(what) => func.unknown.push(what),
            }
        }
        let by_addr: BTreeMap<u64, String> = image
            .functions
            .iter()
            .filter(|(_, f)| f.size > 0)
            .map(|(n, f)| (f.addr, n.clone()))
            .collect();
        for (caller, lit, what) in indirect {
            // Thumb function pointers have bit 0 set.
            let callee = words
                .get(&lit)
                .and_then(|v| by_addr.get(&(v & !1)))
                .cloned();
            if let Some(func) = image.functions.get_mut(&caller) {
                match callee {
                    Some(c) => {
                        func.calls.insert(c);
                    }
                    None => func.unknown.push(what),
                }
            }
        }
        image
    }

    /// The function called `name`.
    pub fn function(&self, name: &str) -> &Function {
        self.functions
            .get(name)
            .unwrap_or_else(|| panic!("no function `{name}` in the image"))
    }

    /// Every function reachable from `roots` by direct calls, roots included.
    pub fn reachable(&self, roots: &[&str]) -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut todo: Vec<String> = roots.iter().map(|s| s.to_string()).collect();
        while let Some(name) = todo.pop() {
            if !seen.insert(name.clone()) {
                continue;
            }
            if let Some(f) = self.functions.get(&name) {
                todo.extend(f.calls.iter().cloned());
            }
        }
        seen
    }

    /// Bytes of code of the functions reachable from `roots`, each counted once.
    pub fn flash(&self, roots: &[&str]) -> u64 {
        self.reachable(roots)
            .iter()
            .filter_map(|n| self.functions.get(n))
            .map(|f| f.size)
            .sum()
    }

    /// Deepest stack use of a call to `name`: its frame plus the deepest callee's.
    /// Panics on recursion or on what the analysis cannot follow.
    pub fn stack_depth(&self, name: &str) -> u64 {
        self.depth(name, &mut Vec::new())
    }

    fn depth(&self, name: &str, path: &mut Vec<String>) -> u64 {
        assert!(
            !path.iter().any(|p| p == name),
            "recursion through {name}: {path:?}"
        );
        let f = self.function(name);
        assert!(
            f.unknown.is_empty(),
            "cannot bound the stack of {name}: {:?}",
            f.unknown
        );
        path.push(name.to_string());
        let deepest = f
            .calls
            .iter()
            .map(|c| self.depth(c, path))
            .max()
            .unwrap_or(0);
        path.pop();
        f.frame + deepest
    }
}

/// `00001f2c <filter_accel_x>:` → `filter_accel_x`.
fn header(line: &str) -> Option<&str> {
    let (addr, rest) = line.split_once(' ')?;
    if addr.is_empty() || !addr.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    rest.strip_prefix('<')?.strip_suffix(">:")
}

/// One disassembled line.
struct Insn<'a> {
    addr: u64,
    mnemonic: &'a str,
    operands: &'a str,
    comment: &'a str,
}

/// `    d126:\tpush\t{r4, r5, r6, r7, lr}\t@ c` → address, `push`, `{r4, r5, r6, r7, lr}`, `c`.
fn instruction(line: &str) -> Option<Insn<'_>> {
    let (addr, rest) = line.split_once(":\t")?;
    let addr = u64::from_str_radix(addr.trim(), 16).ok()?;
    // Comments: `@ 0x358` (`;` in some objdump versions).
    let (rest, comment) = rest.split_once(['@', ';']).unwrap_or((rest, ""));
    let (mnemonic, operands) = rest.split_once('\t').unwrap_or((rest, ""));
    Some(Insn {
        addr,
        mnemonic: mnemonic.trim(),
        operands: operands.trim(),
        comment: comment.trim(),
    })
}

/// `ldr r6, [pc, #136]  @ (c850 <f+0xd0>)` → `0xc850`, the literal's address.
fn literal_load(mnemonic: &str, operands: &str, comment: &str) -> Option<u64> {
    if mnemonic.split('.').next() != Some("ldr") || !operands.contains("[pc") {
        return None;
    }
    let hex = comment.trim_start_matches('(').split_whitespace().next()?;
    u64::from_str_radix(hex, 16).ok()
}

/// The symbol a branch goes to when it leaves the function: `bl 1c1c4 <sqrtf>` → `sqrtf`
/// (`<f+0x18>` is a branch inside `f`, reported as `f`).
fn branch_target<'a>(mnemonic: &str, operands: &'a str) -> Option<&'a str> {
    let base = mnemonic.split('.').next().unwrap_or(mnemonic);
    let is_branch = base == "b"
        || base == "bl"
        || base == "cbz"
        || base == "cbnz"
        || (base.len() == 3
            && base.starts_with('b')
            && base != "bic"
            && base != "bfi"
            && base != "bfc"
            && base != "blx"
            && base != "bkpt");
    if !is_branch {
        return None;
    }
    let sym = operands.split_once('<')?.1.split_once('>')?.0;
    Some(sym.split_once('+').map_or(sym, |(s, _)| s))
}

/// Bytes an instruction takes from the stack (`Err` for an adjustment it cannot size).
fn stack_bytes(mnemonic: &str, operands: &str) -> Result<u64, String> {
    let base = mnemonic.split('.').next().unwrap_or(mnemonic);
    let list = || {
        operands
            .split_once('{')
            .and_then(|(_, r)| r.split_once('}'))
            .map(|(l, _)| l)
    };
    match base {
        "push" => Ok(4 * registers(list().unwrap_or(""))),
        "stmdb" | "stmfd" if operands.starts_with("sp!") => Ok(4 * registers(list().unwrap_or(""))),
        "vpush" => {
            let l = list().unwrap_or("");
            let per = if l.trim_start().starts_with('d') {
                8
            } else {
                4
            };
            Ok(per * registers(l))
        }
        "sub" | "subw" => {
            let ops: Vec<&str> = operands.split(',').map(str::trim).collect();
            match ops.as_slice() {
                ["sp", n] | ["sp", "sp", n] => match n.strip_prefix('#').map(str::parse::<u64>) {
                    Some(Ok(n)) => Ok(n),
                    _ => Err(format!("{mnemonic} {operands}")),
                },
                // `sub sp, r7, #N`: sp restored from the frame pointer (an epilogue).
                _ => Ok(0),
            }
        }
        // `str.w fp, [sp, #-4]!`: a one-register push.
        "str" | "strd" | "vstr" if operands.contains("[sp, #-") && operands.ends_with('!') => {
            let n = operands
                .rsplit_once("#-")
                .and_then(|(_, n)| n.trim_end_matches(['!', ']']).parse::<u64>().ok());
            n.ok_or_else(|| format!("{mnemonic} {operands}"))
        }
        _ => Ok(0),
    }
}

/// Registers in `r4, r5, r7, lr` or `d8-d15`.
fn registers(list: &str) -> u64 {
    list.split(',')
        .map(str::trim)
        .filter(|r| !r.is_empty())
        .map(|r| match r.split_once('-') {
            Some((a, b)) => {
                let n = |s: &str| {
                    s.trim_start_matches(|c: char| c.is_ascii_alphabetic())
                        .parse::<u64>()
                        .unwrap_or(0)
                };
                n(b).saturating_sub(n(a)) + 1
            }
            None => 1,
        })
        .sum()
}

/// Symbols of the panic machinery (core::panicking, the panic handler, failed unwraps,
/// index failures): none may be reachable from the filter code.
pub fn is_panic_symbol(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    [
        "panic",
        "rust_begin_unwind",
        "unwrap_failed",
        "expect_failed",
        "index_fail",
        "assert_failed",
        "slice_end_index",
        "slice_start_index",
    ]
    .iter()
    .any(|p| n.contains(p))
}
