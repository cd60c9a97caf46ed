//! The page generation: the data embedded (parsed back as JSON), decimation keeping the
//! endpoints, sign continuity, the truth resampled, and the errors for bad inputs.

use std::path::{Path, PathBuf};

use super::*;
use crate::log::{estimate_columns, write_table};
use crate::math::quat_exp;

/// A yaw of `deg` degrees (about NED down).
fn yaw(deg: f64) -> [f64; 4] {
    quat_exp([0.0, 0.0, deg.to_radians()])
}

/// An estimate table of `n` rows at 0.04 s: yaw `k·step` degrees, variances `1e-4·(i+1)`,
/// and a rate block `w` (3 elements) to be ignored.
fn estimate(n: usize, step: f64) -> Table {
    let mut t = Table::new(estimate_columns(&["q_0", "q_1", "q_2", "q_3", "w_0"]));
    for k in 0..n {
        let q = yaw(step * k as f64);
        t.t.push(0.04 * k as f64);
        let mut row = q.to_vec();
        row.push(0.1);
        row.extend([1e-4, 2e-4, 3e-4, 4e-4, 1.0]);
        t.rows.push(row);
    }
    t
}

/// The page's embedded JSON, parsed.
fn embedded(html: &str) -> serde_json::Value {
    let start = html
        .find("<script type=\"application/json\" id=\"view-data\">")
        .expect("the data element");
    let rest = &html[start..];
    let body = &rest[rest.find('>').expect(">") + 1..rest.find("</script>").expect("end")];
    serde_json::from_str(body).expect("valid JSON")
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("runtime_view_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    d
}

#[test]
fn decimation_keeps_the_first_and_last_rows_and_at_most_max() {
    assert_eq!(pick(5, 10), [0, 1, 2, 3, 4]);
    assert_eq!(pick(0, 10), Vec::<usize>::new());
    for (n, max) in [(11, 10), (90_001, MAX_FRAMES), (3001, 3000), (7, 1)] {
        let p = pick(n, max);
        assert_eq!(p.len(), max.max(2), "{n} {max}");
        assert_eq!((p[0], *p.last().expect("last")), (0, n - 1), "{n} {max}");
        assert!(p.windows(2).all(|w| w[0] < w[1]), "{n} {max}");
    }
}

#[test]
fn the_page_embeds_the_decimated_attitude_and_the_variances() {
    let est = estimate(10_000, 0.01);
    let f = Frames::new((&est, "est.csv"), None, MAX_FRAMES).expect("frames");
    let html = page(&f, "est.csv", None);
    let d = embedded(&html);
    assert_eq!(d["frames"], MAX_FRAMES);
    assert_eq!(d["rows"], 10_000);
    assert_eq!(d["block"], "q");
    assert!(d["truth"].is_null());
    let t = floats(&d["t"]);
    let q = floats(&d["q"]);
    assert_eq!((t.len(), q.len()), (MAX_FRAMES, 4 * MAX_FRAMES));
    // The first and last rows are frames (exactly), embedded to the micro-second.
    assert_eq!((f.t[0], f.t[MAX_FRAMES - 1]), (est.t[0], est.t[9999]));
    assert_eq!(t[0], 0.0);
    assert!(
        (t[MAX_FRAMES - 1] - est.t[9999]).abs() < 1e-6,
        "{}",
        t[MAX_FRAMES - 1]
    );
    // The last frame is the last row's attitude: yaw 99.99°, to the embedded precision.
    let last = yaw(99.99);
    for i in 0..4 {
        assert!(
            (q[4 * (MAX_FRAMES - 1) + i] - last[i]).abs() < 1e-6,
            "{q:?}"
        );
    }
    let sd = floats(&d["sd"]);
    assert!((sd[1] - 2e-4f64.sqrt()).abs() < 1e-5, "{sd:?}");
    assert_eq!(d["sdColumns"][3], "var_q_3");
    assert!(html.contains("<title>est.csv — attitude replay</title>"));
}

/// The attitude σ a page embeds, per kind of variance columns: an additive filter's four
/// quaternion variances, an error-state filter's three δθ variances (it has no `var_q_0`),
/// or none. Variances `1e-4·(i+1)`; σ embedded to four significant digits.
#[test]
fn the_page_embeds_the_attitude_sigma_of_either_kind_of_filter() {
    let cases: [(&[&str], Option<&str>); 3] = [
        (
            &["var_q_0", "var_q_1", "var_q_2", "var_q_3"],
            Some("quaternion"),
        ),
        (
            &["var_dtheta_q_0", "var_dtheta_q_1", "var_dtheta_q_2"],
            Some("rotation"),
        ),
        (&[], None),
    ];
    for (vars, kind) in cases {
        let mut columns: Vec<String> = ["q_0", "q_1", "q_2", "q_3"].map(String::from).to_vec();
        columns.extend(vars.iter().map(|c| (*c).to_owned()));
        let mut t = Table::new(columns);
        for k in 0..3 {
            t.t.push(0.04 * k as f64);
            let mut row = yaw(k as f64).to_vec();
            row.extend((0..vars.len()).map(|i| 1e-4 * (i + 1) as f64));
            t.rows.push(row);
        }
        let f = Frames::new((&t, "est.csv"), None, MAX_FRAMES).expect("frames");
        let d = embedded(&page(&f, "est.csv", None));
        let Some(kind) = kind else {
            assert!(d["sd"].is_null() && d["sdColumns"].is_null() && d["sdKind"].is_null());
            continue;
        };
        assert_eq!(d["sdKind"], kind);
        assert_eq!(d["sdColumns"], serde_json::json!(vars), "{kind}");
        let sd = floats(&d["sd"]);
        assert_eq!(
            sd.len(),
            3 * vars.len(),
            "{kind}: one σ per column and frame"
        );
        for (i, got) in sd.iter().enumerate() {
            let want = (1e-4 * (i % vars.len() + 1) as f64).sqrt();
            assert!((got - want).abs() < 1e-3 * want, "{kind}: {sd:?}");
        }
    }
}

#[test]
fn signs_are_made_continuous_and_the_truth_is_resampled_and_aligned() {
    let mut est = estimate(100, 1.0);
    for row in est.rows.iter_mut().skip(50).step_by(2) {
        for x in &mut row[..4] {
            *x = -*x; // the same rotations, every other sign flipped
        }
    }
    // The truth: yaw offset by 5°, at 0.02 s (twice the rate), ending at 1.0 s.
    let mut truth = Table::new(vec!["q_0".into(), "q_1".into(), "q_2".into(), "q_3".into()]);
    for k in 0..=50 {
        truth.t.push(0.02 * k as f64);
        truth
            .rows
            .push(yaw(0.5 * k as f64 + 5.0).map(|x| -x).to_vec());
    }
    let f = Frames::new((&est, "e"), Some((&truth, "t")), 1000).expect("frames");
    for w in f.q.windows(2) {
        let dot: f64 = w[0].iter().zip(w[1]).map(|(a, b)| a * b).sum();
        assert!(dot > 0.99, "{w:?}");
    }
    let tr = f.truth.as_ref().expect("truth");
    // Frame 10 (t = 0.4 s) between truth rows: yaw 10° + 5°, the estimate's sign.
    let q10 = tr[10].expect("inside the truth's span");
    let want = yaw(15.0);
    assert!(
        q10.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-9),
        "{q10:?}"
    );
    // After 1.0 s the truth has no sample: no ghost there.
    assert!(tr[25].is_some() && tr[26].is_none(), "{:?}", &tr[24..27]);
}

#[test]
fn another_block_of_unit_quaternions_is_found_and_a_non_unit_one_is_not() {
    let names = [
        "att_0", "att_1", "att_2", "att_3", "v_0", "v_1", "v_2", "v_3",
    ];
    let mut t = Table::new(names.iter().map(|s| (*s).to_owned()).collect());
    t.t.push(0.0);
    t.rows.push(vec![0.0, 1.0, 0.0, 0.0, 2.0, 2.0, 2.0, 2.0]);
    let q = find_quaternion(&t).expect("att");
    assert_eq!(
        (q.block.as_str(), q.cols, q.var),
        ("att", [0, 1, 2, 3], None)
    );
    t.rows[0][1] = 3.0;
    let e = find_quaternion(&t).expect_err("no unit block");
    assert!(e.contains("q_0, q_1, q_2, q_3"), "{e}");
    assert!(e.contains("`t`, att_0, att_1"), "{e}");
}

#[test]
fn the_page_is_self_contained_and_escapes_what_it_embeds() {
    let est = estimate(3, 1.0);
    let f = Frames::new((&est, "x"), None, MAX_FRAMES).expect("frames");
    let html = page(&f, "<b>&\"</script>.csv", None);
    for marker in ["@TITLE@", "@DATA@", "@SCRIPT@"] {
        assert_eq!(TEMPLATE.matches(marker).count(), 1, "{marker}");
        assert!(!html.contains(marker), "{marker}");
    }
    assert!(!SCRIPT.contains("</script"));
    assert_eq!(
        html.matches("</script>").count(),
        2,
        "the data and the script"
    );
    assert!(html.contains("<title>&lt;b&gt;&amp;&quot;&lt;/script&gt;.csv"));
    assert_eq!(embedded(&html)["estimate"], "<b>&\"</script>.csv");
    // No network: nothing fetched, linked or imported.
    for needle in ["http://", "https://", "src=", "href=", "import ", "fetch("] {
        assert!(!html.contains(needle), "{needle}");
    }
}

fn write(d: &Path, name: &str, text: &str) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn files_are_read_and_the_page_written_or_a_clear_error_given() {
    let d = dir("files");
    let est = d.join("est.csv");
    write_table(&est, &estimate(20, 3.0)).expect("write");
    let truth = write(&d, "truth.csv", "t,q_0,q_1,q_2,q_3\n0,1,0,0,0\n1,1,0,0,0\n");
    let out = d.join("view.html");
    let s = write_view(&est, Some(&truth), &out).expect("writes");
    assert_eq!((s.frames, s.rows, s.truth, s.sd), (20, 20, true, true));
    let html = std::fs::read_to_string(&out).expect("read");
    assert_eq!(embedded(&html)["truth"].as_array().map(Vec::len), Some(80));

    let missing = d.join("nope.csv");
    let e = write_view(&missing, None, &out).expect_err("missing");
    assert!(e.starts_with(&missing.display().to_string()), "{e}");
    let bad = write(
        &d,
        "bad.csv",
        "t,q_0,q_1,q_2,q_3\n0,1,0,0,0\n0.04,1,x,0,0\n",
    );
    let e = write_view(&bad, None, &out).expect_err("malformed");
    assert!(
        e.contains("bad.csv:3:") && e.contains("not a number"),
        "{e}"
    );
    let rates = write(&d, "rates.csv", "t,w_0,w_1,w_2\n0,1,2,3\n");
    let e = write_view(&rates, None, &out).expect_err("no quaternion");
    assert!(e.contains("rates.csv: no attitude quaternion"), "{e}");
    let e = write_view(&est, Some(&rates), &out).expect_err("truth without q");
    assert!(e.contains("rates.csv: no attitude quaternion"), "{e}");
    let back = write(&d, "back.csv", "t,q_0,q_1,q_2,q_3\n0,1,0,0,0\n-1,1,0,0,0\n");
    let e = write_view(&back, None, &out).expect_err("backwards");
    assert!(e.contains("goes back in time"), "{e}");
    let zero = write(&d, "zero.csv", "t,q_0,q_1,q_2,q_3\n0,0,0,0,0\n");
    let e = write_view(&zero, None, &out).expect_err("zero");
    assert!(
        e.contains("zero.csv: data row 1 (t = 0 s) has no attitude"),
        "{e}"
    );
    let empty = write(&d, "empty.csv", "t,q_0,q_1,q_2,q_3\n");
    let e = write_view(&empty, None, &out).expect_err("no rows");
    assert!(e.contains("no rows"), "{e}");
    // The page written before is still whole.
    assert_eq!(std::fs::read_to_string(&out).expect("read"), html);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_output_naming_an_input_is_refused_before_anything_is_written() {
    let d = dir("same");
    let est = d.join("est.csv");
    write_table(&est, &estimate(5, 1.0)).expect("write");
    let before = std::fs::read(&est).expect("read");
    let truth = d.join("truth.csv");
    std::fs::copy(&est, &truth).expect("copy");
    for (out, what) in [
        (d.join("./est.csv"), "the estimate"),
        (truth.clone(), "the truth"),
    ] {
        let e = write_view(&est, Some(&truth), &out).expect_err("refused");
        assert!(e.contains(what) && e.contains("refusing"), "{e}");
    }
    assert_eq!(std::fs::read(&est).expect("read"), before);
    let _ = std::fs::remove_dir_all(&d);
}
