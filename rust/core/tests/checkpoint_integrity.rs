//! Checkpoint integrity: a checksum over the payload, checked on resume. A
//! single flipped bit anywhere in a real checkpoint is refused (as corrupt,
//! past the magic), as are truncated files and files of the old format.

use std::path::Path;
use std::time::Duration;
use stochpore_core::ensemble::Control;
use stochpore_core::ensemble::accum::{Kind, encode};
use stochpore_core::ensemble::checkpoint::{self, Options};
use stochpore_core::{Error, Overrides, Plan, Scene};

fn plan() -> Plan {
    let mut s = Scene::load("iso-bench").unwrap();
    s.output.t_end = 2e-10;
    s.output.times = stochpore_core::scene::Times::Count(5);
    s.output.sample_paths = 2;
    s.output.histogram_bins = 4;
    let o = Overrides {
        paths: Some(200),
        seed: Some(3),
        chunk: Some(64),
    };
    Plan::new(&s, &o).unwrap()
}

fn refused(path: &Path, plan: &Plan) -> String {
    match checkpoint::load(path, plan) {
        Ok(_) => panic!("a damaged checkpoint was accepted"),
        Err(e) => {
            assert!(e.is_bad_input(), "{e}");
            assert!(matches!(e, Error::Invalid { .. }), "{e:?}");
            e.to_string()
        }
    }
}

#[test]
fn every_flipped_bit_is_refused() {
    let dir = std::env::temp_dir().join(format!("stochpore-integrity-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.ck");
    let p = plan();
    let opts = Options {
        path: file.clone(),
        every: Duration::ZERO,
        resume: false,
    };
    let out = checkpoint::run(&p, 1, &Control::default(), Some(&opts)).unwrap();
    let good = std::fs::read(&file).unwrap();
    assert!(good.starts_with(checkpoint::MAGIC));
    // The good file resumes.
    assert_eq!(checkpoint::load(&file, &p).unwrap().paths, 200);
    assert_eq!(checkpoint::peek(&file).unwrap().1, 200);

    let bits = good.len() * 8;
    let flips = 1200.min(bits);
    let bad = dir.join("bad.ck");
    let mut corrupt = 0;
    for k in 0..flips {
        let bit = k * bits / flips + (k * 7) % (bits / flips).max(1);
        let mut b = good.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        std::fs::write(&bad, &b).unwrap();
        let msg = refused(&bad, &p);
        assert!(msg.starts_with("checkpoint "), "{msg}");
        if bit / 8 >= checkpoint::MAGIC.len() {
            assert!(msg.contains("corrupt ("), "bit {bit}: {msg}");
            corrupt += 1;
        } else {
            assert!(
                msg.contains("is not a stochpore checkpoint"),
                "bit {bit}: {msg}"
            );
        }
        // peek (Python's checkpoint.info) refuses it too.
        assert!(checkpoint::peek(&bad).is_err());
    }
    assert!(corrupt >= 1000, "{corrupt}");
    // A flip in the payload says checksum mismatch, in those words.
    let mut b = good.clone();
    let mid = b.len() / 2;
    b[mid] ^= 0x10;
    std::fs::write(&bad, &b).unwrap();
    let msg = refused(&bad, &p);
    assert!(msg.ends_with("corrupt (checksum mismatch)"), "{msg}");

    // Truncated and extended files.
    std::fs::write(&bad, &good[..good.len() - 1]).unwrap();
    assert!(refused(&bad, &p).contains("corrupt (truncated or extended"));
    let mut longer = good.clone();
    longer.push(0);
    std::fs::write(&bad, &longer).unwrap();
    assert!(refused(&bad, &p).contains("corrupt (truncated or extended"));
    std::fs::write(&bad, &good[..5]).unwrap();
    assert!(refused(&bad, &p).contains("is not a stochpore checkpoint"));

    // The old format (accumulators without a checksum) is refused with a clear message.
    let fp = checkpoint::fingerprint(&p);
    std::fs::write(&bad, encode(Kind::Run, fp, &out.acc)).unwrap();
    let msg = refused(&bad, &p);
    assert!(
        msg.contains("older stochpore (format 1, without a checksum)"),
        "{msg}"
    );
    assert!(msg.contains("without --resume"), "{msg}");

    // Resuming through the runner refuses a damaged file before any work.
    std::fs::write(&file, &b).unwrap();
    let resume = Options {
        path: file.clone(),
        every: Duration::ZERO,
        resume: true,
    };
    let e = checkpoint::run(&p, 1, &Control::default(), Some(&resume))
        .err()
        .unwrap();
    assert!(e.to_string().contains("corrupt (checksum mismatch)"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
