//! Tests of the update data: the row layout, advantage standardization, lost agents.

mod layout {
    use super::super::*;

    fn env(n: usize, boot: bool) -> (Vec<Step>, Option<Vec<f32>>) {
        let step = Step {
            agents: Vec::new(),
            state: vec![0.0],
            reward: 0.0,
            done: false,
        };
        (vec![step; n], boot.then(|| vec![0.0]))
    }

    #[test]
    fn chunks_never_cross_an_environment_and_pad_its_end() {
        let envs = [env(3, true), env(2, false)];
        let (order, starts) = row_layout(&envs, 2);
        assert_eq!(order, [Some(0), Some(1), Some(2), None, Some(3), Some(4)]);
        assert_eq!(starts, [0, 2, 3]);
        let (order, starts) = row_layout(&envs, 1);
        assert_eq!(order, (0..5).map(Some).collect::<Vec<_>>());
        assert_eq!(starts, [0, 1, 2, 3, 4]);
    }

    #[test]
    fn advantages_are_standardized() {
        // [1, 2, 3]: mean 2, population std √(2/3).
        let a = normalize_advantages(&[1.0, 2.0, 3.0]);
        let s = (2.0f64 / 3.0).sqrt();
        for (x, want) in a.iter().zip([-1.0 / s, 0.0, 1.0 / s]) {
            assert!((f64::from(*x) - want).abs() < 1e-6, "{x} vs {want}");
        }
        assert!(normalize_advantages(&[]).is_empty());
        assert_eq!(normalize_advantages(&[5.0]), [0.0]);
    }
}

mod lost_agents {
    use super::super::*;
    use crate::rollout::AgentStep;

    fn step(active: [bool; 2]) -> Step {
        let agent = |a: bool| AgentStep {
            obs: vec![0.0],
            prior: vec![0.0],
            mask: vec![0.0],
            actions: [0; 3],
            logp: 0.0,
            zeta: [0.5; 3],
            state: (Vec::new(), Vec::new()),
            active: a,
        };
        Step {
            agents: active.iter().map(|&a| agent(a)).collect(),
            state: vec![0.0],
            reward: 0.0,
            done: false,
        }
    }

    #[test]
    fn a_lost_uavs_rows_weigh_nothing_in_its_policy_loss() {
        // UAV 1 is lost from the third transition on; chunks of 2 pad the second env.
        let envs = [
            (
                vec![step([true; 2]), step([true; 2]), step([true, false])],
                None,
            ),
            (vec![step([true, false])], None),
        ];
        let (order, _) = row_layout(&envs, 2);
        let flat: Vec<&Step> = envs.iter().flat_map(|(s, _)| s).collect();
        let dev = Device::Cpu;
        assert!(agent_weights(&flat, &order, 0, &dev).unwrap().is_none());
        let w: Vec<f32> = agent_weights(&flat, &order, 1, &dev)
            .unwrap()
            .unwrap()
            .to_vec1()
            .unwrap();
        // Rows: t0, t1 | t2, pad | t3, pad.
        assert_eq!(w, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    }
}
