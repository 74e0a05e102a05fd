//! Unit tests of the rules on hand-checked situations. The byte-level comparison with the real
//! Minigrid library is `host/warehouse/tests/warehouse_minigrid.rs`.

use std::collections::{HashMap, VecDeque};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

/// Shortest turn/forward sequence from `s` to a state facing `target` (BFS over the real step).
fn go_face(wh: &Warehouse, s: &State, target: Pos) -> Vec<Action> {
    type Pose = (Pos, Dir);
    let key = |s: &State| (s.agent, s.dir);
    let mut prev: HashMap<Pose, Option<(Pose, Action)>> = HashMap::new();
    prev.insert(key(s), None);
    let mut queue = VecDeque::from([*s]);
    while let Some(c) = queue.pop_front() {
        if step_pos(c.agent, c.dir) == target {
            let mut acts = Vec::new();
            let mut k = key(&c);
            while let Some(Some((p, a))) = prev.get(&k) {
                acts.push(*a);
                k = *p;
            }
            acts.reverse();
            return acts;
        }
        for a in [Action::Left, Action::Right, Action::Forward] {
            let n = wh.step(&c, a).state;
            if let std::collections::hash_map::Entry::Vacant(e) = prev.entry(key(&n)) {
                e.insert(Some((key(&c), a)));
                queue.push_back(n);
            }
        }
    }
    panic!("{target:?} unreachable");
}

struct Run<'a> {
    wh: &'a Warehouse,
    s: State,
    events: Vec<Event>,
    last: Transition,
}

impl<'a> Run<'a> {
    fn new(wh: &'a Warehouse) -> Self {
        let s = wh.reset();
        Self {
            wh,
            s,
            events: Vec::new(),
            last: Transition {
                state: s,
                reward: 0.0,
                terminated: false,
                truncated: false,
            },
        }
    }
    fn act(&mut self, a: Action) -> Transition {
        let t = self.wh.step(&self.s, a);
        if let Some(e) = self.wh.label(&self.s, a, &t.state) {
            self.events.push(e);
        }
        self.s = t.state;
        self.last = t;
        t
    }
    fn acts(&mut self, acts: &[Action]) {
        for &a in acts {
            self.act(a);
        }
    }
    fn face(&mut self, target: Pos) {
        let acts = go_face(self.wh, &self.s, target);
        self.acts(&acts);
    }
    fn turn_to(&mut self, d: Dir) {
        while self.s.dir != d {
            self.act(Action::Right);
        }
    }
}

/// The reference's scripted solution on the fixed layout.
fn solve(wh: &Warehouse) -> Run<'_> {
    let mut r = Run::new(wh);
    r.face(wh.layout().key);
    r.act(Action::Pickup);
    r.face(wh.door_pos());
    r.act(Action::Toggle);
    r.act(Action::Forward);
    r.act(Action::Forward);
    r.turn_to(Dir::Left);
    r.act(Action::Toggle);
    r.turn_to(Dir::Down);
    r.act(Action::Drop);
    r.face(wh.layout().box_pos);
    r.act(Action::Pickup);
    r
}

#[test]
fn scripted_solution_succeeds_with_the_true_word() {
    let wh = Warehouse::fixed();
    let r = solve(&wh);
    assert!(r.last.terminated && !r.last.truncated);
    assert!(wh.task_done(&r.s));
    let steps = r.s.step_count;
    let expect = 1.0 - 0.9 * (f64::from(steps) / 660.0);
    assert_eq!(r.last.reward.to_bits(), expect.to_bits());
    assert_eq!(
        r.events,
        [
            Event::PickupKey,
            Event::OpenDoor,
            Event::EnterRoom2,
            Event::CloseDoor,
            Event::DropKey,
            Event::PickupBox
        ]
    );
    let core: Vec<Event> = r.events.into_iter().filter(|e| e.in_true_task()).collect();
    assert_eq!(core, TRUE_TASK);
}

#[test]
fn stage_climbs_one_level_at_a_time_and_falls_back() {
    let wh = Warehouse::fixed();
    let mut r = Run::new(&wh);
    let mut stages = vec![0];
    r.face(wh.layout().key);
    r.act(Action::Pickup);
    stages.push(r.s.stage);
    r.face(wh.door_pos());
    r.act(Action::Toggle);
    stages.push(r.s.stage);
    r.act(Action::Forward);
    r.act(Action::Forward);
    stages.push(r.s.stage);
    r.turn_to(Dir::Left);
    r.act(Action::Toggle);
    stages.push(r.s.stage);
    // Reopening the door regresses to "in room 2, door open, key in hand".
    r.act(Action::Toggle);
    stages.push(r.s.stage);
    assert_eq!(stages, [0, 1, 2, 3, 4, 3]);
}

#[test]
fn door_rules() {
    let wh = Warehouse::fixed();
    let mut r = Run::new(&wh);
    r.face(wh.door_pos());
    // Locked, no key: toggle does nothing, forward is blocked.
    let before = r.s;
    r.act(Action::Toggle);
    r.act(Action::Forward);
    assert_eq!(r.s.door, DoorState::Locked);
    assert_eq!(r.s.agent, before.agent);
    // Fetch the key, come back: toggle unlocks and opens at once.
    r.face(wh.layout().key);
    r.act(Action::Pickup);
    assert_eq!(r.s.carrying(), Some(Item::Key));
    r.face(wh.door_pos());
    r.act(Action::Drop);
    assert_eq!(r.s.key, Place::Carried, "drop onto a locked door");
    r.act(Action::Toggle);
    assert_eq!(r.s.door, DoorState::Open);
    r.act(Action::Drop);
    assert_eq!(r.s.key, Place::Carried, "drop onto an open door");
    // Toggle flips; it never re-locks, even without the key.
    r.act(Action::Toggle);
    assert_eq!(r.s.door, DoorState::Closed);
    r.turn_to(Dir::Down);
    r.act(Action::Drop);
    assert!(matches!(r.s.key, Place::Floor(_)));
    r.turn_to(Dir::Right);
    r.act(Action::Toggle);
    assert_eq!(r.s.door, DoorState::Open);
    r.act(Action::Toggle);
    assert_eq!(r.s.door, DoorState::Closed);
    assert_eq!(
        r.events,
        [
            Event::PickupKey,
            Event::OpenDoor,
            Event::CloseDoor,
            Event::DropKey,
            Event::OpenDoor,
            Event::CloseDoor
        ]
    );
}

#[test]
fn toggling_the_box_destroys_it_and_wrong_pickup_terminates() {
    let wh = Warehouse::fixed();
    let mut r = Run::new(&wh);
    r.face(wh.layout().key);
    r.act(Action::Pickup);
    r.face(wh.door_pos());
    r.act(Action::Toggle);
    r.act(Action::Drop); // onto the open door: no effect
    r.act(Action::Forward);
    r.act(Action::Forward);
    r.turn_to(Dir::Down);
    r.act(Action::Drop);
    r.face(wh.layout().box_pos);
    // Branch: picking the box up now (stage < 5) ends the episode with reward 0.
    let t = wh.step(&r.s, Action::Pickup);
    assert!(t.terminated);
    assert_eq!(t.reward.to_bits(), 0.0f64.to_bits());
    assert!(!wh.task_done(&t.state));
    assert_eq!(t.state.box_place, Place::Carried);
    assert_eq!(
        wh.label(&r.s, Action::Pickup, &t.state),
        Some(Event::PickupBox)
    );
    let t = r.act(Action::Toggle);
    assert_eq!(r.s.box_place, Place::Gone);
    assert!(!t.terminated);
    assert_eq!(r.events.last(), Some(&Event::DestroyBox));
    r.act(Action::Forward); // the cell is empty now
    assert_eq!(r.s.agent, wh.layout().box_pos);
}

#[test]
fn wrong_pickup_continue_lets_the_box_be_carried_and_dropped() {
    let config = Config {
        wrong_pickup: WrongPickup::Continue,
        ..Config::default()
    };
    let wh = Warehouse::new(config, *Warehouse::fixed().layout()).unwrap();
    let mut r = Run::new(&wh);
    r.face(wh.layout().key);
    r.act(Action::Pickup);
    r.face(wh.door_pos());
    r.act(Action::Toggle);
    r.act(Action::Forward);
    r.act(Action::Forward);
    r.turn_to(Dir::Down);
    r.act(Action::Drop);
    r.face(wh.layout().box_pos);
    let t = r.act(Action::Pickup);
    assert!(!t.terminated);
    assert_eq!(r.s.carrying(), Some(Item::Box));
    r.act(Action::Pickup); // hands full: the key stays in place
    r.turn_to(Dir::Up);
    r.act(Action::Drop);
    assert!(matches!(r.s.box_place, Place::Floor(_)));
    assert_eq!(
        &r.events[r.events.len() - 2..],
        [Event::PickupBox, Event::DropBox]
    );
}

#[test]
fn walls_block_and_truncation_at_max_steps() {
    let config = Config {
        max_steps: 5,
        ..Config::default()
    };
    let wh = Warehouse::new(config, *Warehouse::fixed().layout()).unwrap();
    let mut s = wh.reset();
    s = wh.step(&s, Action::Left).state; // faces the top wall from (1, 1)
    for k in 2..=5 {
        let t = wh.step(&s, Action::Forward);
        assert_eq!(t.state.agent, Pos::new(1, 1));
        assert_eq!(t.truncated, k == 5, "step {k}");
        s = t.state;
    }
}

#[test]
fn observation_at_reset_hand_checked() {
    // Agent at (1, 1) facing right: ahead is row y = 1; left (view i < 3) is y <= 0 (wall).
    let wh = Warehouse::fixed();
    let o = wh.observe(&wh.reset());
    assert_eq!(o.direction, Dir::Right);
    assert_eq!(o.cell(3, 6), Some([1, 0, 0]), "agent cell, hands empty");
    assert_eq!(o.cell(2, 6), Some([2, 5, 0]), "wall on the agent's left");
    assert_eq!(
        o.cell(3, 2),
        Some([2, 5, 0]),
        "splitting wall 4 cells ahead at (5, 1)"
    );
    assert_eq!(o.cell(3, 1), Some([0, 0, 0]), "behind the wall is unseen");
    assert_eq!(
        o.cell(4, 2),
        Some([4, 4, 2]),
        "locked yellow door at (5, 2)"
    );
    assert_eq!(o.cell(5, 5), Some([5, 4, 0]), "yellow key at (2, 3)");
    assert_eq!(
        o.cell(1, 5),
        Some([0, 0, 0]),
        "behind the top wall is unseen"
    );
}

#[test]
fn carried_object_shows_in_the_agent_cell() {
    let wh = Warehouse::fixed();
    let mut r = Run::new(&wh);
    r.face(wh.layout().key);
    r.act(Action::Pickup);
    assert_eq!(wh.observe(&r.s).cell(3, 6), Some([5, 4, 0]));
}

#[test]
fn seeded_layouts_obey_the_rules_and_differ() {
    let mut seen = std::collections::HashSet::new();
    for seed in 0..500 {
        let wh = Warehouse::from_seed(seed);
        let l = *wh.layout();
        Warehouse::new(wh.config().clone(), l).unwrap();
        let s = wh.reset();
        let front = step_pos(s.agent, s.dir);
        let c = wh.cell(&s, i32::from(front.x), i32::from(front.y));
        assert!(matches!(c, Cell::Empty | Cell::Wall), "seed {seed}");
        seen.insert(l);
    }
    assert!(seen.len() > 400, "only {} distinct layouts", seen.len());
}

#[test]
fn at_most_one_event_and_stage_moves_by_at_most_one_up() {
    let config = Config {
        wrong_pickup: WrongPickup::Continue,
        ..Config::default()
    };
    let wh = Warehouse::from_config_seed(config, 3).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..50 {
        let mut s = wh.reset();
        for _ in 0..400 {
            // Bias toward interactions so doors and keys change often.
            let a = Action::ALL[rng.random_range(0..7)];
            let t = wh.step(&s, a);
            let _ = wh.label(&s, a, &t.state); // debug-asserts a single event
            assert!(t.state.stage <= s.stage + 1);
            let n = t.state;
            let on = |p: Pos| wh.cell(&n, i32::from(p.x), i32::from(p.y));
            assert!(on(n.agent).passable(), "agent inside {:?}", on(n.agent));
            if let (Place::Floor(k), Place::Floor(b)) = (n.key, n.box_place) {
                assert_ne!(k, b, "key and box on one cell");
            }
            let carried = [(Item::Key, [5, 4, 0]), (Item::Box, [7, 3, 0])]
                .into_iter()
                .find(|&(i, _)| n.carrying() == Some(i))
                .map_or([1, 0, 0], |(_, c)| c);
            assert_eq!(wh.observe(&n).cell(3, 6), Some(carried));
            s = t.state;
            if t.terminated || t.truncated {
                break;
            }
        }
    }
}

#[test]
fn invalid_layouts_are_refused_with_the_field() {
    let mut l = *Warehouse::fixed().layout();
    l.box_pos = Pos::new(6, 2); // right behind the door
    let e = Warehouse::new(Config::default(), l).unwrap_err();
    assert!(e.to_string().contains("`box`"), "{e}");
    let mut l = *Warehouse::fixed().layout();
    l.key = Pos::new(7, 2);
    assert!(Warehouse::new(Config::default(), l).is_err());
    let e = Warehouse::new(Config::with_size(5, 6), l).unwrap_err();
    assert!(matches!(e, WarehouseError::Size { .. }));
    // Deserializing goes through the same checks.
    let mut json = serde_json::to_value(Warehouse::fixed()).unwrap();
    assert!(serde_json::from_value::<Warehouse>(json.clone()).is_ok());
    json["layout"]["agent"] = serde_json::json!({"x": 0, "y": 1});
    let e = serde_json::from_value::<Warehouse>(json).unwrap_err();
    assert!(e.to_string().contains("`agent`"), "{e}");
}

#[test]
fn slip_outcomes() {
    let sw = SlipWarehouse::new(Warehouse::fixed(), 0.2).unwrap();
    let o = sw.outcomes(Action::Forward);
    assert_eq!(o.len(), 3);
    assert!((o.iter().map(|p| p.1).sum::<f64>() - 1.0).abs() < 1e-12);
    assert_eq!(sw.outcomes(Action::Toggle), [(Action::Toggle, 1.0)]);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 20_000;
    let slipped = (0..n)
        .filter(|_| sw.executed(Action::Left, &mut rng) != Action::Left)
        .count();
    let frac = slipped as f64 / f64::from(n);
    assert!((frac - 0.2).abs() < 0.02, "{frac}");
    assert!(SlipWarehouse::new(Warehouse::fixed(), 1.5).is_err());
    let still = SlipWarehouse::new(Warehouse::fixed(), 0.0).unwrap();
    let s = still.reset();
    assert_eq!(
        still.step(&s, Action::Forward, &mut rng),
        Warehouse::fixed().step(&s, Action::Forward)
    );
}

#[test]
fn action_names_round_trip() {
    for a in Action::ALL {
        assert_eq!(a.name().parse::<Action>().unwrap(), a);
        assert_eq!(Action::from_index(a.index()), Some(a));
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            format!("\"{}\"", a.name())
        );
    }
    assert!("jump".parse::<Action>().is_err());
    for (i, e) in Event::ALL.iter().enumerate() {
        assert_eq!(usize::from(e.index()), i);
        assert_eq!(
            serde_json::to_string(e).unwrap(),
            format!("\"{}\"", EVENTS[i])
        );
    }
}
