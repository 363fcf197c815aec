"""The stand-alone plan validator: replays a plan document against a map, one message per
failure kind (a bad robot start, an invalid move and the rule it breaks, a missed goal, cost
figures that disagree with the model)."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from tilebots.planner.bounds import lower_bounds
from tilebots.planner.cost import Cost, step_cost
from tilebots.planner.move import Move, MoveRule, check_move
from tilebots.planner.plan import Plan, PlanDocument
from tilebots.planner.problem import Problem


class ValidationStatus(enum.Enum):
    VALID = "valid"
    BAD_ROBOT_START = "bad robot start"
    INVALID_MOVE = "invalid move"
    GOAL_NOT_REACHED = "goal not reached"
    COST_MISMATCH = "cost mismatch"


@dataclass(frozen=True)
class Validation:
    """The outcome of validating a plan; ``cost`` is set whenever every move was valid (and
    the costs were asked for, :func:`validate_plan`)."""

    status: ValidationStatus
    message: str
    cost: Cost | None = None
    lower_bound: int = 0
    total_lower_bound: int = 0
    move_index: int | None = None
    rule: MoveRule | None = None
    plan: Plan | None = None

    @property
    def valid(self) -> bool:
        return self.status is ValidationStatus.VALID


def validate_plan(problem: Problem, plan: Plan, costs: bool = True) -> Validation:
    """Validate a planner's own plan (flat indices); ``costs=False``: only whether every move
    is valid and the goal reached, without the cost figures and bounds (``cost`` stays
    ``None``): the executor's question, for about a third of the time."""
    return _replay(problem, plan, claimed=None, costs=costs)


def validate_document(problem: Problem, document: PlanDocument) -> Validation:
    """Validate a plan file against the problem of its map."""
    workspace = problem.workspace
    robot = None
    if document.robot_start is not None:
        cell = document.robot_start
        if not workspace.inside(cell) or workspace.index(cell) not in problem.start:
            return Validation(
                ValidationStatus.BAD_ROBOT_START,
                f"robot_start {list(cell)} is not a start tile",
            )
        robot = workspace.index(cell)
    moves = []
    for i, (pickup, dropoff) in enumerate(document.moves):
        if not workspace.inside(pickup):
            return _invalid(i, MoveRule.PICKUP_OUTSIDE, pickup, dropoff)
        if not workspace.inside(dropoff):
            return _invalid(i, MoveRule.DROPOFF_OUTSIDE, pickup, dropoff)
        moves.append(Move(workspace.index(pickup), workspace.index(dropoff)))
    return _replay(problem, Plan(tuple(moves), robot), claimed=document.cost)


def _invalid(index: int, rule: MoveRule, pickup: tuple, dropoff: tuple) -> Validation:
    return Validation(
        ValidationStatus.INVALID_MOVE,
        f"move {index} (pickup {list(pickup)}, dropoff {list(dropoff)}): {rule.value}",
        move_index=index,
        rule=rule,
    )


def _replay(problem: Problem, plan: Plan, claimed, costs: bool = True) -> Validation:
    workspace = problem.workspace
    config = problem.start
    robot = plan.robot_start
    pickup_sum = carry_sum = 0
    # Valid moves keep a connected start connected, so rule 1 needs only the pickup's
    # neighbourhood (check_move's ``connected``); maps guarantee it, this makes sure.
    connected = config.is_connected()
    for i, move in enumerate(plan.moves):
        rule = check_move(config, move, connected)
        if rule is not None:
            return _invalid(i, rule, workspace.cell(move.pickup), workspace.cell(move.dropoff))
        if costs:
            d_p, d_d = step_cost(config, robot, move)
            pickup_sum += d_p
            carry_sum += d_d
        config = config.moved(move.pickup, move.dropoff)
        robot = move.dropoff
    cost = Cost(pickup_sum, carry_sum, len(plan.moves)) if costs else None
    bound = total_bound = 0
    if costs:
        bounds = lower_bounds(problem, plan.robot_start)
        bound, total_bound = bounds["lower_bound"], bounds["total_lower_bound"]
    if config != problem.goal:
        missing = len(problem.goal) - config.overlap(problem.goal)
        return Validation(
            ValidationStatus.GOAL_NOT_REACHED,
            f"after the last move ({len(plan.moves)} moves) {missing} goal cells are still empty",
            cost=cost,
            lower_bound=bound,
            total_lower_bound=total_bound,
            plan=plan,
        )
    if claimed and cost is not None:
        actual = cost.as_dict() | {"lower_bound": bound, "total_lower_bound": total_bound}
        for key in ("total", "pickup", "carry", "moves", "lower_bound", "total_lower_bound"):
            if key in claimed and claimed[key] != actual[key]:
                return Validation(
                    ValidationStatus.COST_MISMATCH,
                    f"cost.{key}: the plan claims {claimed[key]}, the model gives {actual[key]}",
                    cost=cost,
                    lower_bound=bound,
                    total_lower_bound=total_bound,
                    plan=plan,
                )
    return Validation(
        ValidationStatus.VALID,
        "valid",
        cost=cost,
        lower_bound=bound,
        total_lower_bound=total_bound,
        plan=plan,
    )
