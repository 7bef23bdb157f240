"""OfficeWorld map, walls and labels; OfficeWorldMail's counting labels."""

from __future__ import annotations

from collections import deque

import pytest

from cra_lang.envs.base import DOWN, LEFT, RIGHT, UP
from cra_lang.envs.officeworld import (
    FORBIDDEN,
    HEIGHT,
    MAIL_CELL,
    OBJECTS,
    START,
    WIDTH,
    OfficeWorld,
    OfficeWorldMail,
    move,
)

Cell = tuple[int, int]
COFFEES: list[Cell] = [c for c, o in OBJECTS.items() if o == "f"]
OFFICE: Cell = (4, 4)


def bfs(src: Cell, dst: Cell, avoid: set[Cell]) -> list[int]:
    """Shortest action sequence from ``src`` to ``dst`` that never enters a cell of ``avoid``."""
    prev: dict[Cell, tuple[Cell, int] | None] = {src: None}
    queue = deque([src])
    while queue:
        cell = queue.popleft()
        if cell == dst:
            break
        for a in (UP, RIGHT, DOWN, LEFT):
            nxt = move(cell, a)
            if nxt not in prev and (nxt == dst or nxt not in avoid):
                prev[nxt] = (cell, a)
                queue.append(nxt)
    assert dst in prev, f"{dst} unreachable from {src}"
    actions: list[int] = []
    cell = dst
    while prev[cell] is not None:
        cell, a = prev[cell]  # type: ignore[misc]
        actions.append(a)
    return actions[::-1]


def objects_except(*keep: Cell) -> set[Cell]:
    return {c for c in OBJECTS if c not in keep}


def step_out_and_back(cell: Cell) -> list[int]:
    """Two actions that leave ``cell`` to an object-free neighbour and come back."""
    for a, back in ((UP, DOWN), (DOWN, UP), (LEFT, RIGHT), (RIGHT, LEFT)):
        nxt = move(cell, a)
        if nxt != cell and nxt not in OBJECTS:
            return [a, back]
    raise AssertionError(cell)


def nonempty(labels: list[frozenset[str]]) -> list[str]:
    return [next(iter(s)) for s in labels if s]


# -- map ----------------------------------------------------------------------------------------
def test_map_objects() -> None:
    assert (WIDTH, HEIGHT, START) == (12, 9, (2, 1))
    assert OBJECTS[(7, 4)] == "e" and OBJECTS[(4, 4)] == "g"
    assert sorted(COFFEES) == [(3, 6), (8, 2)]
    assert sorted(c for c, o in OBJECTS.items() if o == "n") == sorted(
        [(4, 1), (7, 1), (4, 7), (7, 7), (1, 4), (10, 4)]
    )
    assert [OBJECTS[c] for c in [(1, 1), (1, 7), (10, 7), (10, 1)]] == list("abcd")


def test_doors_are_exactly_the_documented_ones() -> None:
    """Every move across a room boundary is blocked, except through the listed doors."""
    doors = set()
    for y in (1, 7):
        for x in (2, 5, 8):
            doors |= {((x, y), RIGHT), ((x + 1, y), LEFT)}
    for x in (1, 4, 7, 10):
        doors |= {((x, 5), UP), ((x, 6), DOWN)}
    for x in (1, 10):
        doors |= {((x, 2), UP), ((x, 3), DOWN)}
    for x in range(WIDTH):
        for y in range(HEIGHT):
            for a, (dx, dy) in ((UP, (0, 1)), (RIGHT, (1, 0)), (DOWN, (0, -1)), (LEFT, (-1, 0))):
                nx, ny = x + dx, y + dy
                outside = not (0 <= nx < WIDTH and 0 <= ny < HEIGHT)
                crosses = outside or nx // 3 != x // 3 or ny // 3 != y // 3
                blocked = crosses and ((x, y), a) not in doors
                assert ((x, y, a) in FORBIDDEN) == blocked, (x, y, a)
                assert move((x, y), a) == ((x, y) if blocked else (nx, ny))


def test_every_cell_is_reachable() -> None:
    reached = {START}
    frontier = [START]
    while frontier:
        cell = frontier.pop()
        for a in range(4):
            nxt = move(cell, a)
            if nxt not in reached:
                reached.add(nxt)
                frontier.append(nxt)
    assert len(reached) == WIDTH * HEIGHT


# -- OfficeWorld --------------------------------------------------------------------------------
def test_encoding_round_trips() -> None:
    env = OfficeWorld()
    obs, _ = env.reset(seed=0)
    assert env.decode(obs) == START and env.num_states == 108
    assert {env.encode(x, y) for x in range(WIDTH) for y in range(HEIGHT)} == set(range(108))


def test_coffee_then_office_without_decorations() -> None:
    env = OfficeWorld()
    env.reset(seed=0)
    coffee = COFFEES[1]
    acts = bfs(START, coffee, objects_except(coffee))
    acts += bfs(coffee, OFFICE, objects_except(OFFICE))
    labels = [env.step(a)[4]["labels"] for a in acts]
    assert nonempty(labels) == ["f", "g"]
    assert env.position == OFFICE


def test_labels_hold_while_standing() -> None:
    """As in reward_machines: a blocked move on a coffee cell labels f again."""
    env = OfficeWorld()
    env.reset(seed=0)
    for a in bfs(START, (8, 2), objects_except((8, 2))):
        env.step(a)
    assert env.label() == {"f"}
    assert env.step(UP)[4]["labels"] == {"f"}  # wall above (8, 2)
    assert env.position == (8, 2)


def test_each_letter_is_reachable() -> None:
    for cell, obj in OBJECTS.items():
        env = OfficeWorld()
        env.reset(seed=0)
        labels = [env.step(a)[4]["labels"] for a in bfs(START, cell, objects_except(cell))]
        assert nonempty(labels) == [obj]


# -- OfficeWorldMail ----------------------------------------------------------------------------
def mail_script(mail: int) -> list[int]:
    """Collect ``mail`` items, confirm the box is empty, brew ``mail`` coffees, deliver them."""
    coffee = COFFEES[0]
    acts = bfs(START, MAIL_CELL, objects_except(MAIL_CELL))
    acts += step_out_and_back(MAIL_CELL) * mail  # mail - 1 more items, then the empty box
    acts += bfs(MAIL_CELL, coffee, objects_except(coffee))
    acts += step_out_and_back(coffee) * (mail - 1)
    acts += bfs(coffee, OFFICE, objects_except(OFFICE))
    acts += step_out_and_back(OFFICE) * (mail - 1)
    return acts


@pytest.mark.parametrize("mail", [1, 2, 3])
def test_mail_coffee_delivery_label_sequence(mail: int) -> None:
    env = OfficeWorldMail()
    obs, info = env.reset(seed=0, options={"mail": mail})
    assert info["mail"] == mail and env.decode(obs) == (*START, mail)
    labels = []
    for a in mail_script(mail):
        obs, _, _, truncated, info = env.step(a)
        labels.append(info["labels"])
        assert not truncated
    assert nonempty(labels) == ["e"] * mail + ["x"] + ["f"] * mail + ["g"] * mail
    assert env.mail_left == 0 and env.decode(obs) == (*OFFICE, 0)


def test_mail_counts_down_in_the_observation() -> None:
    env = OfficeWorldMail()
    env.reset(seed=0, options={"mail": 2})
    for a in bfs(START, MAIL_CELL, objects_except(MAIL_CELL)):
        obs = env.step(a)[0]
    assert env.label() == {"e"} and env.decode(obs) == (*MAIL_CELL, 1)
    out, back = step_out_and_back(MAIL_CELL)
    assert env.decode(env.step(out)[0])[2] == 1
    obs, _, _, _, info = env.step(back)
    assert info["labels"] == {"e"} and env.decode(obs) == (*MAIL_CELL, 0)
    env.step(out)
    assert env.step(back)[4]["labels"] == {"x"} and env.mail_left == 0


def test_mail_labels_hold_on_arrival_only() -> None:
    """Standing on a coffee machine (a blocked move) does not brew a second coffee."""
    env = OfficeWorldMail()
    env.reset(seed=0, options={"mail": 1})
    for a in bfs(START, (8, 2), objects_except((8, 2))):
        env.step(a)
    assert env.label() == {"f"}
    assert env.step(UP)[4]["labels"] == frozenset()
    assert env.step(RIGHT)[4]["labels"] == frozenset()


def test_mail_amount_is_uniform_over_1_to_3() -> None:
    env = OfficeWorldMail()
    assert {env.reset(seed=s)[1]["mail"] for s in range(60)} == {1, 2, 3}
    assert env.num_states == 108 * 4
    with pytest.raises(ValueError):
        env.reset(options={"mail": 4})


def test_mail_decoration_label() -> None:
    env = OfficeWorldMail()
    env.reset(seed=0, options={"mail": 1})
    labels = [env.step(a)[4]["labels"] for a in bfs(START, (4, 1), objects_except((4, 1)))]
    assert nonempty(labels) == ["n"]
