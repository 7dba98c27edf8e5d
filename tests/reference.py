"""Plain NumPy references of the kernels: the same updates and the same draws,
written independently of qlearn's code, straight from Sutton and Barto's boxes."""

from __future__ import annotations

import numpy as np


def sample(p, u):
    """Gymnasium's categorical_sample with a given uniform draw."""
    return int(np.argmax(np.cumsum(p) > u))


def choose(q, allowed, epsilon, u, v):
    if u < epsilon:
        options = [a for a in range(len(q)) if allowed[a]]
    else:
        best = max(q[a] for a in range(len(q)) if allowed[a])
        options = [a for a in range(len(q)) if allowed[a] and q[a] == best]
    return options[int(v * len(options))]


def train(mdp, rule, episodes, alpha, gamma, epsilon, env_rng, agent_rng):
    """Returns (Q tables, returns, lengths). rule: q, sarsa, expected-sarsa, double-q."""
    S, A = mdp.n_states, mdp.n_actions
    Q = np.zeros((2 if rule == "double-q" else 1, S, A))
    returns, lengths = [], []

    def pick(s):
        q = Q[0, s] if rule != "double-q" else Q[0, s] + Q[1, s]
        return choose(q, mdp.allowed[s], epsilon, agent_rng.random(), agent_rng.random())

    for _ in range(episodes):
        s = sample(mdp.initial, env_rng.random())
        a = pick(s)
        G, t = 0.0, 0
        while True:
            k = sample(mdp.prob[s, a], env_rng.random())
            s2, r, done = mdp.next_state[s, a, k], mdp.reward[s, a, k], mdp.terminated[s, a, k]
            t += 1
            cut = mdp.max_steps is not None and t >= mdp.max_steps
            a2 = pick(s2) if rule == "sarsa" and not done else -1
            i = 0
            if rule == "double-q":
                i = 0 if agent_rng.random() < 0.5 else 1
            ok = mdp.allowed[s2]
            if done:
                target = r
            elif rule == "q":
                target = r + gamma * max(Q[0, s2, b] for b in range(A) if ok[b])
            elif rule == "sarsa":
                target = r + gamma * Q[0, s2, a2]
            elif rule == "expected-sarsa":
                vals = [Q[0, s2, b] for b in range(A) if ok[b]]
                total = 0.0
                for x in vals:
                    total += x
                target = r + gamma * (epsilon * (total / len(vals)) + (1 - epsilon) * max(vals))
            else:
                # argmax_b Q_i(s', b), ties broken uniformly at random (one draw)
                top = max(Q[i, s2, b] for b in range(A) if ok[b])
                ties = [b for b in range(A) if ok[b] and Q[i, s2, b] == top]
                best_b = ties[int(agent_rng.random() * len(ties))]
                target = r + gamma * Q[1 - i, s2, best_b]
            Q[i, s, a] += alpha * (target - Q[i, s, a])
            G += r
            if done or cut:
                break
            s = s2
            a = a2 if rule == "sarsa" else pick(s)
        returns.append(G)
        lengths.append(t)
    return Q, np.array(returns), np.array(lengths)
