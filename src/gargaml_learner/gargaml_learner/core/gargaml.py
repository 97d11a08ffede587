"""GARGAML (paper Algorithm 1, section 4.4): MAML-style meta-learning of the critics'
initial parameters on top of SAC + GCP + HER.

Per cycle, for the sampled train tasks T_i:
  1. collect episodes with the meta actor pi_phi into each task buffer R_i (all tasks side
     by side on an env with enough task groups, e.g. one simulator per task: see
     ``Collector.collect_tasks``; else one task after the other);
  2. ``inner_adapt``: task-specific copies theta_i (critics: ``inner_updates`` plain
     SGD steps on the TD loss, a pure differentiable function of theta) and phi_i
     (actor: Adam steps against the adapted critics) on HER batches of R_i;
  3. collect post-adaptation episodes with pi_phi_i into R_meta_i (side by side, as 1.);
  4. ``meta_update_critic``: one Adam step (meta_lr) on the critics' initial
     parameters theta with the gradient of the post-adaptation TD loss
     ``mean_i L(theta_i(theta), R_meta_i)`` (meta batch 128), either differentiated
     through the inner SGD steps (``second_order``) or first-order (the gradient at
     the adapted parameters); clipped to ``meta_grad_clip``. The actor gets no
     meta-step (appendix F): its initial parameters are transferred as the mean of
     the adapted copies phi_i. Targets: Polyak towards theta after the meta-update,
     with the rate of ``inner_updates`` SAC steps, 1 - (1 - tau)^inner_updates.
Steps 2-4 are a meta-iteration. A cycle runs ``meta_iterations`` of them (the paper:
one; default ``gradient_updates // inner_updates``, so the actor gets as many steps as
SAC+HER's per cycle); only the first rolls its adapted actors out (step 3), the others
reuse R_meta_i.

TD targets (inner and meta) are computed under no_grad with the target critics
and the actor (the meta actor phi for inner batches, phi_i for meta batches),
outside the differentiated path. Inner critic steps therefore read only
precomputed tensors, which is what lets ``torch.func.vmap`` run all tasks'
inner loops as one batched computation.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
import numpy as np
import torch
from torch import Tensor
from torch.func import grad, vmap

from .algorithms import OffPolicyAlgorithm, mean_stats, policy_success
from .buffer import EpisodeReplayBuffer
from .episodes import EpisodeCollector, TaskRequest
from .networks import SquashedGaussianActor, TwinQ
from .sac import actor_loss, critic_td_loss, polyak_update, td_target
from .sac_fast import adam_step, gradient_fns, set_grads
from .sac_manual import actor_layers, actor_weights, critic_layers, layers_of, params_of

Params = dict[str, Tensor]


@dataclass
class TDData:
    """Precomputed TD-regression data. Shapes: x [..., B, in_dim], action [..., B, A], y [..., B]
    (leading dims: [k] inner steps, [n_tasks, k] or [n_tasks] for the meta batch)."""

    x: Tensor
    action: Tensor
    y: Tensor


def inner_adapt_critic(critic: TwinQ, params: Params, data: TDData, lr: float,
                       max_norm: float | None = None) -> Params:
    """k plain SGD steps theta_{j+1} = theta_j - lr * grad L(theta_j, batch_j), data [k, B, ...].

    ``max_norm``: each step's gradient scaled down to that global norm (None: the plain
    step). Plain SGD steps grow with the TD loss, so one loss spike can throw theta_i far
    from theta, where the first-order meta-gradient is taken.
    Pure (torch.func.grad): differentiable w.r.t. ``params`` when called under an outer
    torch.func.grad (second order); works under vmap over tasks.
    """
    loss_grad = grad(lambda p, x, a, y: critic_td_loss(critic, p, x, a, y))
    for j in range(data.x.shape[0]):
        params = sgd_step(params, loss_grad(params, data.x[j], data.action[j], data.y[j]), lr, max_norm)
    return params


def sgd_step(params: Params, g: Params, lr: float, max_norm: float | None) -> Params:
    """params - lr * g, with g first scaled down to global norm ``max_norm`` (None: as it is)."""
    if max_norm is not None:
        norm = torch.sqrt(sum((g[k] ** 2).sum() for k in params))
        scale = torch.clamp(max_norm / (norm + 1e-6), max=1.0)
        g = {k: v * scale for k, v in g.items()}
    return {k: params[k] - lr * g[k] for k in params}


def adapt_critics(critic: TwinQ, params: Params, inner: TDData, lr: float, max_norm: float | None = None
                  ) -> Params:
    """theta_i = inner_adapt_critic(params, inner_i) for every task of inner [n_tasks, k, B, ...],
    vmapped over the tasks: stacked [n_tasks, ...] per parameter."""
    def per_task(x, a, y):
        return inner_adapt_critic(critic, params, TDData(x, a, y), lr, max_norm)
    return vmap(per_task)(inner.x, inner.action, inner.y)


def meta_objective(critic: TwinQ, params: Params, inner: TDData, meta: TDData, lr: float,
                   max_norm: float | None = None) -> Tensor:
    """Post-adaptation TD loss mean_i L(inner_adapt_critic(params, inner_i), meta_i).

    inner: [n_tasks, k, B, ...], meta: [n_tasks, Bm, ...].
    """
    def per_task(ix, ia, iy, mx, ma, my):
        adapted = inner_adapt_critic(critic, params, TDData(ix, ia, iy), lr, max_norm)
        return critic_td_loss(critic, adapted, mx, ma, my)
    return vmap(per_task)(inner.x, inner.action, inner.y, meta.x, meta.action, meta.y).mean()


def second_order_meta_gradient(critic: TwinQ, params: Params, inner: TDData, meta: TDData, lr: float,
                               max_norm: float | None = None) -> tuple[Params, Tensor]:
    """Exact gradient of :func:`meta_objective` w.r.t. the critics' initial ``params``, through
    the inner SGD steps (Hessian-vector products via nested torch.func.grad). Returns (grads, loss)."""
    params = {k: v.detach() for k, v in params.items()}
    g, loss = torch.func.grad_and_value(lambda p: meta_objective(critic, p, inner, meta, lr, max_norm))(params)
    return g, loss.detach()


def first_order_meta_gradient(critic: TwinQ, adapted: Params, meta: TDData) -> tuple[Params, Tensor]:
    """First-order MAML: mean_i grad L(theta_i, meta_i) evaluated at the adapted theta_i
    (stacked [n_tasks, ...], from the inner loop that just ran), treating d theta_i / d theta = I.
    Returns (grads, meta loss)."""
    adapted = {k: v.detach() for k, v in adapted.items()}

    def grad_at(theta, mx, ma, my):
        return torch.func.grad_and_value(lambda p: critic_td_loss(critic, p, mx, ma, my))(theta)
    g, loss = vmap(grad_at)(adapted, meta.x, meta.action, meta.y)
    return {k: v.mean(0) for k, v in g.items()}, loss.mean().detach()


class Gargaml(OffPolicyAlgorithm):
    """GARGAML: per-task buffers R_i, post-adaptation buffers R_meta_i, critic meta-update.

    One optimiser per parameter: the critics' initial theta by ``meta_critic_opt`` (the
    meta-update), the temperature by ``alpha_opt`` (inner steps), each actor copy phi_i by its
    own inner Adam; the initial actor phi by none (it is the mean of the copies). The SAC agent
    is therefore built without optimisers of its own.
    """

    name = "gargaml"
    sac_optimisers = False

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        for task in self.cfg.train_tasks:
            self.buffers[task] = self.make_buffer()
            self.buffers[f"meta/{task}"] = self.make_buffer()
        self.meta_critic_opt = torch.optim.Adam(self.sac.critic.parameters(), lr=self.cfg.meta_lr, foreach=True)
        self.alpha_opt = torch.optim.Adam([self.sac.log_alpha], lr=self.cfg.alpha_lr, foreach=True)
        # task -> its actor copy phi_i and that copy's inner Adam, kept across meta-iterations
        # (reset to phi at the start of each; only the Adam moments carry over)
        self.actor_copies: dict[str, tuple[SquashedGaussianActor, torch.optim.Adam]] = {}
        self._grad_fns = gradient_fns(self.sac.update_impl == "compiled") if self.manual else {}

    def buffer_for(self, task: str) -> EpisodeReplayBuffer:
        return self.buffer_for_key(task)

    @property
    def manual(self) -> bool:
        """Whether the SAC steps (TD targets, inner critic SGD steps, inner actor and temperature
        steps, the first-order meta-gradient) use the hand-derived gradients of sac_manual.py, as
        SAC+HER's and MTL's ``SAC.update`` does (``sac_update: manual | compiled``): every arm then
        runs the same update code. ``autograd``: torch.func / autograd, as SAC's autograd update."""
        return self.sac.update_impl != "autograd"

    def execution(self) -> dict[str, str]:
        meta = "second-order (torch.func through the inner steps)" if self.cfg.second_order else "first-order"
        return {**super().execution(), "meta_gradient": meta}

    def _dtype(self) -> torch.dtype:
        return torch.bfloat16 if self.sac.autocast else torch.float32

    def _bounds(self) -> tuple[float, float]:
        return self.sac.actor.log_std_min, self.sac.actor.log_std_max

    def autocast(self) -> torch.autocast:
        """bf16 hidden-layer matmuls where ``precision: bfloat16`` (as SAC's updates: parameters,
        optimiser states, losses and adapted parameters stay float32)."""
        return torch.autocast("cpu", torch.bfloat16, enabled=self.sac.autocast)

    def meta_buffer_for(self, task: str) -> EpisodeReplayBuffer:
        return self.buffer_for_key(f"meta/{task}")

    # --- data ---
    @torch.no_grad()
    def td_data(self, buffer: EpisodeReplayBuffer, n_batches: int, batch_size: int,
                actor: SquashedGaussianActor) -> TDData:
        """n_batches HER batches with TD targets from ``actor`` and the target critics: [n, B, ...]."""
        xs, acts, ys = [], [], []
        for _ in range(n_batches):
            b = self.sample(buffer, batch_size)
            x = self.normalizer.inputs(b["obs"], b["goal"])
            x_next = self.normalizer.inputs(b["next_obs"], b["goal"])
            if self.manual:
                eps_next = torch.randn(x_next.shape[0], self.action_dim)  # actor.sample's draw
                ys.append(self._grad_fns["target"](
                    actor_weights(actor_layers(actor)), critic_layers(self.sac.critic_target), x_next, b["reward"],
                    b["discount"], self.sac.alpha, eps_next, self._bounds(), self.sac.clip_return, self._dtype()))
            else:
                with self.autocast():
                    ys.append(td_target(actor, self.sac.critic_target, x_next, b["reward"], self.sac.alpha,
                                        b["discount"], self.sac.clip_return).float())
            xs.append(x)
            acts.append(b["action"])
        return TDData(torch.stack(xs), torch.stack(acts), torch.stack(ys))

    # --- inner loop ---
    def inner_adapt(self, inner: TDData, tasks: list[str] | None = None
                    ) -> tuple[Params, list[SquashedGaussianActor], list[dict]]:
        """Task-specific copies for each task of ``inner`` [n_tasks, k, B, ...].

        Critics: :func:`adapt_critics` (stacked [n_tasks, ...]). Actors: copies of phi, Adam
        (inner_actor_lr) for k steps against the adapted critics; the temperature is
        updated alongside (shared, like the actor it is transferred, not meta-learned).
        The actor copies' Adam moments persist per task (``tasks``) across meta-iterations:
        with fresh moments every inner step is a sign step of size lr on every weight, a
        random walk that kept the policy from learning even FetchReach.
        Returns (adapted critics, actor copies, inner stats).
        """
        n_tasks, k = inner.x.shape[:2]
        tasks = tasks or [f"task{i}" for i in range(n_tasks)]
        params = {name: v.detach() for name, v in self.sac.critic.named_parameters()}
        if self.manual:
            adapted = self._adapt_critics_manual(params, inner)
        else:
            with torch.no_grad(), self.autocast():
                adapted = adapt_critics(self.sac.critic, params, inner, self.cfg.inner_critic_lr,
                                        self.cfg.inner_grad_clip)
        actors, stats = [], []
        for i in range(n_tasks):
            actor_i, opt = self._actor_copy(tasks[i])
            theta_i = {name: v[i] for name, v in adapted.items()}
            step = self._actor_step_manual if self.manual else self._actor_step_autograd
            stats += [step(actor_i, opt, theta_i, inner.x[i, j]) for j in range(k)]
            actors.append(actor_i)
        return adapted, actors, stats

    def _actor_step_autograd(self, actor_i: SquashedGaussianActor, opt: torch.optim.Adam, theta_i: Params,
                             x: Tensor) -> dict[str, Tensor]:
        """One Adam step of the actor copy (and the temperature) against the critics theta_i, x [B, in_dim]."""
        with self.autocast():
            loss, logp = actor_loss(actor_i, self.sac.critic, theta_i, x, self.sac.alpha)
        total = loss + self.sac.temperature_loss(logp)
        opt.zero_grad(set_to_none=True)
        self.alpha_opt.zero_grad(set_to_none=True)
        total.backward()
        opt.step()
        if self.sac.learn_alpha:
            self.alpha_opt.step()
        return {"actor_loss": loss.detach(), "entropy": -logp.detach().mean()}

    @torch.no_grad()
    def _actor_step_manual(self, actor_i: SquashedGaussianActor, opt: torch.optim.Adam, theta_i: Params,
                           x: Tensor) -> dict[str, Tensor]:
        """:meth:`_actor_step_autograd` with SAC's hand-derived actor gradients (same noise draw)."""
        linears = actor_layers(actor_i)
        eps = torch.randn(x.shape[0], self.action_dim)  # actor.sample's draw
        dw, db, d_log_alpha, loss, logp = self._grad_fns["actor_step"](
            actor_weights(linears), layers_of(theta_i, self.sac.critic.n_layers), x, self.sac.alpha, eps,
            self.sac.target_entropy, self._bounds(), self._dtype())
        set_grads([m.weight for m in linears], dw)
        set_grads([m.bias for m in linears], db)
        adam_step(opt)
        if self.sac.learn_alpha:
            self.sac.log_alpha.grad = d_log_alpha
            self.alpha_opt.step()
        return {"actor_loss": loss, "entropy": -logp.mean()}

    @torch.no_grad()
    def _adapt_critics_manual(self, params: Params, inner: TDData) -> Params:
        """:func:`adapt_critics` with SAC's hand-derived critic gradients, one task after the other:
        stacked [n_tasks, ...] per parameter."""
        n_layers, copies = self.sac.critic.n_layers, []
        for i in range(inner.x.shape[0]):
            theta = params
            for j in range(inner.x.shape[1]):
                dw, db, _ = self._grad_fns["td"](layers_of(theta, n_layers), inner.x[i, j], inner.action[i, j],
                                                 inner.y[i, j], self._dtype())
                theta = sgd_step(theta, params_of(dw, db), self.cfg.inner_critic_lr, self.cfg.inner_grad_clip)
            copies.append(theta)
        return {name: torch.stack([c[name] for c in copies]) for name in params}

    @torch.no_grad()
    def _first_order_meta_gradient_manual(self, adapted: Params, meta: TDData) -> tuple[Params, Tensor]:
        """:func:`first_order_meta_gradient` with SAC's hand-derived critic gradients."""
        grads, losses = [], []
        for i in range(meta.x.shape[0]):
            theta_i = {name: v[i] for name, v in adapted.items()}
            dw, db, loss = self._grad_fns["td"](layers_of(theta_i, self.sac.critic.n_layers), meta.x[i],
                                                meta.action[i], meta.y[i], self._dtype())
            grads.append(params_of(dw, db))
            losses.append(loss)
        return {name: torch.stack([g[name] for g in grads]).mean(0) for name in adapted}, torch.stack(losses).mean()

    def _actor_copy(self, task: str) -> tuple[SquashedGaussianActor, torch.optim.Adam]:
        """The task's copy phi_i, set to the initial actor phi, and its inner Adam (the task's
        moments so far). One module per task, reused: a deepcopy and a new optimiser every
        meta-iteration cost more than the copy's Adam step."""
        if task not in self.actor_copies:
            actor_i = copy.deepcopy(self.sac.actor)
            self.actor_copies[task] = (actor_i, torch.optim.Adam(actor_i.parameters(), lr=self.cfg.inner_actor_lr,
                                                                 fused=True))
        actor_i, opt = self.actor_copies[task]
        with torch.no_grad():
            torch._foreach_copy_(list(actor_i.parameters()), list(self.sac.actor.parameters()))
        return actor_i, opt

    # --- outer loop ---
    def meta_update_critic(self, inner: TDData, meta: TDData, adapted: Params) -> dict[str, Tensor]:
        """One meta-step on the critics' initial parameters (actor untouched), then Polyak targets.
        adapted: the inner loop's critic copies, stacked [n_tasks, ...] (what first order needs;
        second order differentiates through the inner steps again)."""
        critic = self.sac.critic
        params = dict(critic.named_parameters())
        if self.cfg.second_order:  # differentiates through the inner steps: torch.func on top of either path
            with self.autocast():
                g, loss = second_order_meta_gradient(critic, params, inner, meta, self.cfg.inner_critic_lr,
                                                     self.cfg.inner_grad_clip)
        elif self.manual:
            g, loss = self._first_order_meta_gradient_manual(adapted, meta)
        else:
            with self.autocast():
                g, loss = first_order_meta_gradient(critic, adapted, meta)
        for k, p in params.items():
            p.grad = g[k]
        grad_norm = torch.nn.utils.clip_grad_norm_(list(params.values()), self.cfg.meta_grad_clip)
        self.meta_critic_opt.step()
        self.meta_critic_opt.zero_grad(set_to_none=True)
        # One meta-iteration stands for `inner_updates` critic steps: move the targets as far as
        # that many Polyak steps would (SAC does one per gradient step). With one plain step at
        # the paper's tau = 0.001 the targets would keep ~90 % of their random init after 50 epochs.
        polyak_update(self.sac.critic_target, critic, 1.0 - (1.0 - self.sac.tau) ** self.cfg.inner_updates)
        return {"meta_loss": loss, "meta_grad_norm": grad_norm.detach()}

    @torch.no_grad()
    def transfer_actor(self, actors: list[SquashedGaussianActor]) -> None:
        """Initial actor <- mean of the adapted copies (no meta-gradient, appendix F)."""
        for name, p in self.sac.actor.named_parameters():
            p.copy_(torch.stack([dict(a.named_parameters())[name] for a in actors]).mean(0))

    def sample_tasks(self) -> list[str]:
        tasks = list(self.cfg.train_tasks)
        n = len(tasks) if self.cfg.meta_tasks is None else min(self.cfg.meta_tasks, len(tasks))
        return [tasks[i] for i in sorted(self.rng.choice(len(tasks), n, replace=False))]

    def stacked_td_data(self, buffers: list[EpisodeReplayBuffer], n_batches: int, batch_size: int,
                        actors: list[SquashedGaussianActor]) -> TDData:
        """td_data of each task's buffer (with that task's actor) stacked: [n_tasks, n_batches, B, ...]."""
        parts = [self.td_data(b, n_batches, batch_size, a) for b, a in zip(buffers, actors)]
        return TDData(*(torch.stack([getattr(d, f) for d in parts]) for f in ("x", "action", "y")))

    def meta_td_data(self, tasks: list[str], actors: list[SquashedGaussianActor]) -> TDData:
        """The meta batch [n_tasks, meta_batch_size, ...], TD targets from each phi_i.

        ``meta_batch_source: meta`` (Algorithm 1): all from R_meta_i (R_i for a task with no
        post-adaptation data, as offline). ``task_and_meta``: half from R_meta_i, half from R_i,
        so that the critics' only training signal sees all of the task's experience, not just
        the post-adaptation half of it."""
        c = self.cfg
        meta_buffers = [self.meta_buffer_for(t) if len(self.meta_buffer_for(t)) else self.buffer_for(t)
                        for t in tasks]
        if c.meta_batch_source == "meta":
            parts = [self.stacked_td_data(meta_buffers, 1, c.meta_batch_size, actors)]
        else:
            half = c.meta_batch_size // 2
            parts = [self.stacked_td_data(meta_buffers, 1, c.meta_batch_size - half, actors),
                     self.stacked_td_data([self.buffer_for(t) for t in tasks], 1, half, actors)]
        return TDData(*(torch.cat([getattr(d, f)[:, 0] for d in parts], 1) for f in ("x", "action", "y")))

    def meta_iteration(self, tasks: list[str], post_adaptation_rollouts=None) -> tuple[list[dict], dict]:
        """Inner adaptation on R_i, optional rollouts of the adapted actors (they fill R_meta_i),
        meta-update of the critics on R_meta_i (R_i for tasks with no post-adaptation data, as
        offline; ``meta_batch_source``), actor transfer. Returns (inner stats, meta stats)."""
        c = self.cfg
        inner = self.stacked_td_data([self.buffer_for(t) for t in tasks], c.inner_updates, c.batch_size,
                                     [self.sac.actor] * len(tasks))
        adapted, actors, stats = self.inner_adapt(inner, tasks)
        if post_adaptation_rollouts is not None:
            post_adaptation_rollouts(actors)
        meta = self.meta_td_data(tasks, actors)
        meta_stats = self.meta_update_critic(inner, meta, adapted)
        self.transfer_actor(actors)
        self.grad_updates += 1
        return stats, meta_stats

    def train_epoch(self, collector: EpisodeCollector) -> dict[str, float]:
        c = self.cfg
        meta_episodes = c.meta_episodes or int(collector.env.num_envs)
        stats, meta_stats, successes, post_successes = [], [], [], []
        for _ in range(c.cycles):
            tasks = self.sample_tasks()
            # Algorithm 1: rollouts of pi_phi into R_i, all tasks at once where the env runs
            # several tasks side by side (collect_tasks); each task's episodes stored as they arrive.
            # The first scripted_envs instances act with the task's controller, as in SAC+HER's and
            # MTL's collection (the same data for every arm); the post-adaptation ones never do.
            requests = [TaskRequest(task, c.episodes_per_cycle, self.policy(scripted_task=task)) for task in tasks]
            for task, eps in zip(tasks, collector.collect_tasks(requests, goal_split=c.train_goal_split)):
                self.store(self.buffer_for(task), eps)
                successes.append(policy_success(eps, c.scripted_envs))

            def post_adaptation_rollouts(actors: list[SquashedGaussianActor], tasks=tasks) -> None:
                # rollouts of each pi_phi_i into R_meta_i, side by side like the ones above
                requests = [TaskRequest(task, meta_episodes, self.policy(a)) for task, a in zip(tasks, actors)]
                for task, eps in zip(tasks, collector.collect_tasks(requests, goal_split=c.train_goal_split,
                                                                    phase="meta")):
                    self.store(self.meta_buffer_for(task), eps)
                    post_successes.append(eps.success)
            # The first meta-iteration of a cycle rolls its adapted actors out into R_meta_i
            # (Algorithm 1); the others reuse R_meta_i, as offline epochs do. One meta-step per
            # cycle would give the critics ~40x fewer Adam steps than SAC+HER at equal env steps.
            for m in range(c.meta_iterations_per_cycle):
                s, ms = self.meta_iteration(tasks, post_adaptation_rollouts if m == 0 else None)
                stats += s
                meta_stats.append(ms)
        return {"task": "+".join(c.train_tasks), "train_success": float(np.concatenate(successes).mean()),
                "post_adapt_success": float(np.concatenate(post_successes).mean()),
                "alpha": float(self.sac.alpha), **mean_stats(stats), **mean_stats(meta_stats),
                "critic_loss": float(torch.stack([m["meta_loss"] for m in meta_stats]).mean())}

    def train_offline_epoch(self, n_updates: int) -> dict[str, float]:
        """``n_updates`` meta-iterations on stored data only: inner adaptation on R_i, meta-update
        on R_meta_i (R_i where no post-adaptation episodes are stored: there is no env to roll
        the adapted actors out in)."""
        c = self.cfg
        tasks = [t for t in c.train_tasks if len(self.buffer_for(t)) > 0]
        if not tasks:
            raise RuntimeError(f"offline epoch: no stored episodes for the tasks {c.train_tasks}")
        stats, meta_stats = [], []
        for _ in range(n_updates):
            s, m = self.meta_iteration(tasks)
            stats += s
            meta_stats.append(m)
        out = {"task": "+".join(tasks), "alpha": float(self.sac.alpha), **mean_stats(stats), **mean_stats(meta_stats)}
        out["critic_loss"] = out["meta_loss"]
        return out

    def state_dict(self, include_buffers: bool = True) -> dict:
        return {**super().state_dict(include_buffers), "meta_critic_opt": self.meta_critic_opt.state_dict(),
                "alpha_opt": self.alpha_opt.state_dict(),
                "inner_actor_opt": {task: opt.state_dict() for task, (_, opt) in self.actor_copies.items()}}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        self.meta_critic_opt.load_state_dict(state["meta_critic_opt"])
        self.alpha_opt.load_state_dict(state["alpha_opt"])
        self.actor_copies = {}
        for task, opt_state in state.get("inner_actor_opt", {}).items():
            _, opt = self._actor_copy(task)
            opt.load_state_dict(opt_state)
