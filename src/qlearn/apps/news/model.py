"""News recommendation: which article to show a reader of a given segment.

Two models over one table of click rates ``ctr[segment, article]``:

- the contextual bandit: a reader of segment g (drawn with ``segment_weights``) is
  shown one article a and clicks with probability ctr[g, a]; one step an episode,
  gamma 0. The best article per segment is the exact optimum.
- sessions: a reader stays for several articles, and what they were shown changes
  what they click next. Each reader has an interest level 0..levels-1 (starting in
  the middle). An article of kind "quality" raises it by one when clicked; "bait"
  lowers it by one, clicked or not. A click comes with probability
  ctr[g, a] x interest_factor[interest], and the reader stays for another article
  with probability stay[interest] (or leaves: the episode ends). Bait has the higher
  click rate now and the lower one later, so with gamma > 0 the best policy is not
  the greedy bandit's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qlearn.errors import UserError, is_integer
from qlearn.mdp import FiniteMDP

SEGMENTS = ("sports fans", "politics readers", "casual readers")
ARTICLES = (
    "match report",
    "transfer rumours (bait)",
    "policy analysis",
    "scandal (bait)",
    "explainer",
    "celebrity gossip (bait)",
)
# clicks per impression by segment (rows) and article (columns)
CTR = (
    (0.30, 0.42, 0.05, 0.12, 0.10, 0.15),
    (0.05, 0.10, 0.28, 0.40, 0.22, 0.12),
    (0.12, 0.20, 0.10, 0.25, 0.18, 0.33),
)
BAIT = (False, True, False, True, False, True)


def _array(name: str, x: Any, shape: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise UserError(f"{name} must be numbers, got {x!r}") from None
    if shape is not None and a.shape != shape:
        raise UserError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise UserError(f"{name} must be finite numbers")
    return a


@dataclass(frozen=True)
class NewsProblem:
    """The click rates and the readers' behaviour.

    Attributes
    ----------
    ctr : tuple of tuple of float
        The click rate of each article for each segment.
    segment_weights : tuple of float
        The share of readers of each segment.
    bait : tuple of bool
        Which articles are bait (they lower a reader's interest).
    levels : int
        Interest levels, 0 to levels - 1.
    interest_factor, stay : tuple of float
        By interest: the factor on the click rates, the chance to read another article.
    segment_names, article_names : tuple of str
        For people.

    Examples
    --------
    >>> p = NewsProblem()
    >>> p.n_segments, p.n_articles, p.best_articles().tolist()
    (3, 6, [1, 3, 5])
    """

    ctr: tuple[tuple[float, ...], ...] = CTR
    segment_weights: tuple[float, ...] = (0.4, 0.35, 0.25)
    bait: tuple[bool, ...] = BAIT
    levels: int = 5  # interest levels 0..levels-1
    interest_factor: tuple[float, ...] = (0.2, 0.45, 0.7, 0.9, 1.0)  # clicks scale by this
    stay: tuple[float, ...] = (0.3, 0.5, 0.7, 0.85, 0.9)  # another article, by interest
    segment_names: tuple[str, ...] = SEGMENTS
    article_names: tuple[str, ...] = ARTICLES
    _ctr: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ctr = _array("ctr", self.ctr)
        if ctr.ndim != 2 or ctr.size == 0:
            raise UserError(f"ctr must be a (segments, articles) table, got shape {ctr.shape}")
        if ((ctr < 0) | (ctr > 1)).any():
            raise UserError("ctr holds click probabilities: every entry must be in [0, 1]")
        G, M = ctr.shape
        w = _array("segment_weights", self.segment_weights, (G,))
        if (w < 0).any() or abs(w.sum() - 1.0) > 1e-9:
            raise UserError(f"segment_weights must be {G} non-negative numbers adding to 1")
        if len(self.bait) != M:
            raise UserError(f"bait needs one flag per article ({M}), got {len(self.bait)}")
        if not is_integer(self.levels) or self.levels < 2:
            raise UserError(f"levels must be a whole number of at least 2, got {self.levels!r}")
        for name in ("interest_factor", "stay"):
            a = _array(name, getattr(self, name), (self.levels,))
            if ((a < 0) | (a > 1)).any():
                raise UserError(f"{name} holds probabilities: every entry must be in [0, 1]")
        if max(self.stay) >= 1.0:
            raise UserError("stay must be below 1 at every level: every session ends")
        if len(self.segment_names) != G or len(self.article_names) != M:
            raise UserError(f"give {G} segment names and {M} article names")
        object.__setattr__(self, "_ctr", ctr)

    @property
    def n_segments(self) -> int:
        return int(self._ctr.shape[0])

    @property
    def n_articles(self) -> int:
        return int(self._ctr.shape[1])

    @property
    def click_rates(self) -> NDArray[np.float64]:
        """(segments, articles): ctr as an array."""
        return self._ctr.copy()

    def best_articles(self) -> NDArray[np.int64]:
        """The bandit's optimum: the article of highest click rate per segment.

        Returns
        -------
        ndarray of int64, shape (segments,)

        Examples
        --------
        >>> p = NewsProblem()
        >>> p.best_articles().tolist()
        [1, 3, 5]
        """
        return np.argmax(self._ctr, axis=1).astype(np.int64)

    def bandit_value(self, policy: Any) -> float:
        """Exact clicks per reader of a policy (an article per segment) on the bandit.

        Parameters
        ----------
        policy : array_like of int
            An article a segment.

        Returns
        -------
        float

        Examples
        --------
        >>> p = NewsProblem()
        >>> round(p.bandit_value(p.best_articles()), 4)
        0.3905
        """
        pi = np.asarray(policy, dtype=np.int64)
        w = np.asarray(self.segment_weights)
        return float(w @ self._ctr[np.arange(self.n_segments), pi])

    # ----------------------------------------------------------------- models
    def bandit_mdp(self) -> FiniteMDP:
        """The contextual bandit as a FiniteMDP: a state per segment, one step an
        episode, outcome 0 a click (reward 1), outcome 1 none.

        Returns
        -------
        FiniteMDP

        Examples
        --------
        >>> mdp = NewsProblem().bandit_mdp()
        >>> mdp.n_states, mdp.n_actions, mdp.n_outcomes
        (3, 6, 2)
        """
        G, M = self._ctr.shape
        prob = np.stack([self._ctr, 1.0 - self._ctr], axis=2)
        reward = np.zeros((G, M, 2))
        reward[:, :, 0] = 1.0
        return FiniteMDP(
            prob,
            np.zeros((G, M, 2), np.int64) + np.arange(G)[:, None, None],
            reward,
            np.ones((G, M, 2), bool),
            np.ones((G, M), bool),
            np.asarray(self.segment_weights, dtype=np.float64),
            state_names=self.segment_names,
            action_names=self.article_names,
        )

    def session_state(self, segment: int, interest: int) -> int:
        """The state of a reader of ``segment`` at ``interest``.

        Parameters
        ----------
        segment, interest : int

        Returns
        -------
        int

        Examples
        --------
        >>> p = NewsProblem()
        >>> p.session_state(0, 0), p.session_state(1, 0)
        (0, 5)
        """
        return segment * self.levels + interest

    def session_mdp(self, *, max_steps: int | None = 100) -> FiniteMDP:
        """Sessions as a FiniteMDP: state (segment, interest), outcomes (click or not) x
        (stay or leave).

        Parameters
        ----------
        max_steps : int or None, default 100
            Truncation.

        Returns
        -------
        FiniteMDP

        Examples
        --------
        >>> p = NewsProblem()
        >>> p.session_mdp().n_states
        15
        """
        G, M, L = self.n_segments, self.n_articles, self.levels
        factor, stay = np.asarray(self.interest_factor), np.asarray(self.stay)
        bait = np.asarray(self.bait)
        S = G * L
        prob = np.zeros((S, M, 4))
        nxt = np.zeros((S, M, 4), np.int64)
        reward = np.zeros((S, M, 4))
        term = np.zeros((S, M, 4), bool)
        for g in range(G):
            for i in range(L):
                s = self.session_state(g, i)
                click = self._ctr[g] * factor[i]  # (M,)
                # interest after the article: bait lowers it; quality clicked raises it
                after_click = np.where(bait, max(i - 1, 0), min(i + 1, L - 1))
                after_none = np.where(bait, max(i - 1, 0), i)
                for k, (clicked, stays) in enumerate(
                    ((True, True), (True, False), (False, True), (False, False))
                ):
                    level = after_click if clicked else after_none
                    p_click = click if clicked else 1.0 - click
                    p_stay = stay[level] if stays else 1.0 - stay[level]
                    prob[s, :, k] = p_click * p_stay
                    nxt[s, :, k] = g * L + level
                    reward[s, :, k] = 1.0 if clicked else 0.0
                    term[s, :, k] = not stays
        initial = np.zeros(S)
        initial[np.arange(G) * L + L // 2] = self.segment_weights
        names = tuple(f"{self.segment_names[g]}, interest {i}" for g in range(G) for i in range(L))
        return FiniteMDP(
            prob,
            nxt,
            reward,
            term,
            np.ones((S, M), bool),
            initial,
            max_steps=max_steps,
            state_names=names,
            action_names=self.article_names,
        )

    def greedy_session_policy(self) -> NDArray[np.int64]:
        """The greedy bandit's policy on sessions: the article of highest click
        probability now, in every (segment, interest) state.

        Returns
        -------
        ndarray of int64

        Examples
        --------
        >>> p = NewsProblem()
        >>> p.greedy_session_policy().shape
        (15,)
        """
        factor = np.asarray(self.interest_factor)
        G, L = self.n_segments, self.levels
        now = self._ctr[:, None, :] * factor[None, :, None]  # (G, L, M)
        return np.argmax(now.reshape(G * L, -1), axis=1).astype(np.int64)


def news_mdp(kind: str = "sessions", **settings: Any) -> FiniteMDP:
    """The news problem (``NewsProblem``'s settings as keywords) as a FiniteMDP:
    ``kind`` "sessions" (gamma > 0 pays) or "bandit" (one reader, one step).

    Parameters
    ----------
    kind : {"sessions", "bandit"}, default "sessions"
        Sessions (gamma > 0 pays) or the bandit (one reader, one step).
    **settings
        NewsProblem's fields.

    Returns
    -------
    FiniteMDP

    Raises
    ------
    UserError
        An unknown kind or a bad setting.

    Examples
    --------
    >>> news_mdp().n_states, news_mdp("bandit").n_states
    (15, 3)
    """
    if kind not in ("sessions", "bandit"):
        raise UserError(f"kind must be 'sessions' or 'bandit', got {kind!r}")
    try:
        problem = NewsProblem(**settings)
    except TypeError as e:
        raise UserError(f"news_mdp: {e}") from None
    return problem.session_mdp() if kind == "sessions" else problem.bandit_mdp()
