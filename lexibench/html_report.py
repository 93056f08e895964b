"""``lexibench report RUN... -o report.html``: one static, self-contained HTML page of runs.

The page holds, in this order:

- the main table (Unseen/Seen/Overall per method, with gain rows: paired-bootstrap 95% CI
  and McNemar p) and the paired comparisons in full (b, c, pairs);
- per split, the per-task table, with each comparison's per-task gain and McNemar p;
- the ablation table of every run with several arms (each arm against the first);
- the plots found in the run directories (every ``*.png`` in a run directory and its
  ``plots/`` subdirectory, embedded as data URIs, captioned by file name);
- the provenance of every run (its manifest: configuration, digests, versions, git hash);
- per task, every episode: outcome, failure reason, keyframes, its video (a ``<video>``
  element with a path relative to the page, when the run recorded one) and its decision
  log (per keyframe: status, subtask, atomic action, monitor decision and reason, from the
  record's ``steps[].info``).

Every number comes from :mod:`lexibench.report` (the same code as ``lexibench table``);
per-task and ablation gains are :func:`lexibench.report.paired_comparison` applied to
the episodes of one task or to one pair of arms. Nothing is fetched from a network: CSS
and JS are inline, plots are data URIs, and videos are files next to the runs.

Every table sorts by a column when its header is clicked (numbers numerically, ``-``
last; a second click reverses). The page also sorts on load (by clicking the header) from its URL fragment, ``#sort=COL``,
``#sort=COL:desc`` or ``#sort=TABLE_ID:COL[:desc]`` (several separated by ``,``), where
COL is a column's ``data-key`` (its header, lower case, non-alphanumerics as ``-``).
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
import re
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from .errors import LexibenchError
from .interfaces import MONITOR_INFO, SUBTASK_INFO
from .report import GROUP_TITLES, Tables, build_tables, fmt_ms, paired_comparison
from .store import iter_runs

__all__ = ["build_report", "write_report", "find_plots", "column_key"]

_NUM = re.compile(r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def column_key(header: str) -> str:
    """The ``data-key`` of a column header (what ``#sort=`` names)."""
    return re.sub(r"[^a-z0-9]+", "-", header.lower()).strip("-") or "col"


def _e(text: Any) -> str:
    return html.escape("" if text is None else str(text), quote=True)


def _sort_value(text: str) -> str | None:
    """A numeric sort key from a formatted cell ("34.17 ± 2.02", "+5.00 [...]", "3/6")."""
    m = _NUM.search(text or "")
    return m.group(0) if m and text.strip() not in ("-", "") else None


def _cell(value: Any, sort: Any = None, cls: str = "", raw_html: bool = False) -> str:
    text = value if raw_html else _e(value)
    if sort is None and not raw_html:
        sort = _sort_value(str(value))
    attrs = ""
    if sort is not None and not (isinstance(sort, float) and math.isnan(sort)):
        attrs += f' data-sort="{_e(sort)}"'
    if cls:
        attrs += f' class="{cls}"'
    return f"<td{attrs}>{text}</td>"


def _table(table_id: str, header: Sequence[str], bodies: Sequence[Sequence[str]], caption: str = "",
           foot: Sequence[str] = ()) -> str:
    """A sortable table; each body is a list of ``<tr>`` strings that sort together."""
    keys, used = [], set()
    for h in header:
        k = column_key(h)
        while k in used:
            k += "-"
        used.add(k)
        keys.append(k)
    head = "".join(f'<th data-key="{k}" title="sort by {_e(h)}">{_e(h)}</th>' for h, k in zip(header, keys))
    out = [f'<table class="sortable" id="{_e(table_id)}">']
    if caption:
        out.append(f"<caption>{_e(caption)}</caption>")
    out.append(f"<thead><tr>{head}</tr></thead>")
    if all(len(b) == 1 for b in bodies):
        out.append("<tbody>" + "".join(b[0] for b in bodies) + "</tbody>")
    else:  # grouped rows (a method and its gain rows) sort as one block
        out.extend("<tbody>" + "".join(b) + "</tbody>" for b in bodies)
    if foot:
        out.append("<tfoot>" + "".join(foot) + "</tfoot>")
    out.append("</table>")
    return "\n".join(out)


def _row(cells: Iterable[str], cls: str = "") -> str:
    return f'<tr{f" class={chr(34)}{cls}{chr(34)}" if cls else ""}>' + "".join(cells) + "</tr>"


# ----------------------------------------------------------------------------- tables

def _main_section(tables: Tables) -> str:
    header, rows = tables.main_rows()
    bodies: list[list[str]] = []
    for r in rows:
        gain = r[0].startswith("  gain vs")
        tr = _row([_cell(r[0].strip(), sort=None if gain else r[0], cls="name")] + [_cell(c) for c in r[1:]],
                  "gain" if gain else "")
        if gain and bodies:
            bodies[-1].append(tr)
        else:
            bodies.append([tr])
    parts = ["<h2 id=\"main\">Main table</h2>",
             "<p>Success rate (%), mean ± std over seeds (std across the seed-level group averages); "
             "gains in points with paired-bootstrap 95% CI and McNemar's exact p.</p>",
             _table("main-table", header, bodies)]
    comp = tables.comparisons
    if not comp.empty:
        h = ["Method", "Baseline", "Group", "Gain (pp)", "95% CI", "Pairs", "b (base failed)", "c (base won)",
             "McNemar p"]
        body = []
        for r in comp.itertuples():
            body.append([_row([
                _cell(r.method, sort=r.method), _cell(r.base, sort=r.base), _cell(GROUP_TITLES.get(r.group, r.group)),
                _cell(f"{r.gain:+.2f}", r.gain), _cell(f"[{r.ci_low:+.2f}, {r.ci_high:+.2f}]", r.ci_low),
                _cell(r.n_pairs, r.n_pairs), _cell(r.b, r.b), _cell(r.c, r.c), _cell(f"{r.mcnemar_p:.3g}", r.mcnemar_p),
            ])])
        parts += ["<h3>Paired comparisons</h3>", _table("comparisons-table", h, body)]
    return "\n".join(parts)


def _per_task_section(tables: Tables) -> str:
    df = tables.results.records
    pairs = list(dict.fromkeys((r.base, r.method) for r in tables.comparisons.itertuples()))
    parts = ['<h2 id="per-task">Per-task tables</h2>']
    for split in tables.splits():
        header, rows = tables.per_task_rows(split)
        gain_cols = []
        for base, other in pairs:
            gain_cols += [f"{other} vs {base}: gain", f"{other} vs {base}: p"]
        body, foot = [], []
        for r in rows:
            cells = [_cell(r[0], sort=r[0], cls="name")] + [_cell(c) for c in r[1:]]
            if r[0] == "Avg.":
                for base, other in pairs:
                    c = tables.comparisons[(tables.comparisons.base == base) & (tables.comparisons.method == other)
                                           & (tables.comparisons.group == split)]
                    if c.empty:
                        cells += [_cell("-"), _cell("-")]
                    else:
                        c = c.iloc[0]
                        cells += [_cell(f"{c.gain:+.2f}", c.gain), _cell(f"{c.mcnemar_p:.3g}", c.mcnemar_p)]
                foot.append(_row(cells, "avg"))
                continue
            for base, other in pairs:
                # the same paired statistics as the group rows, on this task's episodes only
                pc = paired_comparison(df[df.task == r[0]], base, other)
                pc = pc[pc.group == split]
                if pc.empty:
                    cells += [_cell("-"), _cell("-")]
                else:
                    c = pc.iloc[0]
                    cells += [_cell(f"{c.gain:+.2f}", c.gain), _cell(f"{c.mcnemar_p:.3g}", c.mcnemar_p)]
            body.append([_row(cells)])
        parts.append(f"<h3>{_e(GROUP_TITLES.get(split, split))} tasks</h3>")
        parts.append("<p>Success rate (%) per task, mean ± std over seeds"
                     + ("; gains in points and McNemar p on the task's paired episodes" if pairs else "") + ".</p>")
        parts.append(_table(f"per-task-{split}", header + gain_cols, body, foot=foot))
    return "\n".join(parts)


def _ablation_section(tables: Tables) -> str:
    res = tables.results
    runs = {}
    for m in res.methods:
        runs.setdefault(m.run, []).append(m)
    out = []
    for run_id, methods in runs.items():
        if len(methods) < 2:
            continue
        manifest = res.manifests[run_id]
        arm_cfg = {a["name"]: a for a in manifest["config"]["arms"]}
        order = tables.group_order()
        ref = methods[0]
        header = ["Arm", "Backbone", "Wrapper", "Planner", "Wrapper options"] + [GROUP_TITLES[g] for g in order] + [
            f"Overall gain vs {ref.label}", "McNemar p"]
        body = []
        for m in methods:
            a = arm_cfg.get(m.arm, {})
            g = tables.groups[tables.groups.method == m.label].set_index("group")
            cells = [_cell(m.label, sort=m.label, cls="name"), _cell(a.get("backbone") or "-"),
                     _cell(a.get("wrapper") or "-"), _cell(a.get("planner") or "-"),
                     _cell(json.dumps(a.get("wrapper_options") or {}, sort_keys=True), sort="")]
            cells += [_cell(fmt_ms(g.loc[k, "mean"], g.loc[k, "std"]) if k in g.index else "-") for k in order]
            if m is ref:
                cells += [_cell("(reference)", sort=0), _cell("-")]
            else:
                pc = paired_comparison(res.records, ref.label, m.label)
                pc = pc[pc.group == "overall"]
                if pc.empty:
                    cells += [_cell("-"), _cell("-")]
                else:
                    c = pc.iloc[0]
                    cells += [_cell(f"{c.gain:+.2f} [{c.ci_low:+.2f}, {c.ci_high:+.2f}]", c.gain),
                              _cell(f"{c.mcnemar_p:.3g}", c.mcnemar_p)]
            body.append([_row(cells)])
        out.append(f"<h3>Run {_e(run_id)}</h3>")
        out.append(_table(f"ablation-{column_key(run_id)}", header, body))
    if not out:
        return ""
    return '<h2 id="ablation">Ablation</h2>\n<p>Every arm of a run against its first arm, on the same episodes.</p>\n' + \
        "\n".join(out)


# ----------------------------------------------------------------------------- plots and provenance

def find_plots(run_dir: str | os.PathLike) -> list[Path]:
    """The PNG files a report shows for a run: ``*.png`` in it and in its ``plots/``, sorted."""
    d = Path(run_dir)
    return sorted(d.glob("*.png")) + sorted((d / "plots").glob("*.png"))


def _plots_section(run_dirs: Sequence[Path], run_ids: Sequence[str]) -> str:
    figs = []
    for d, rid in zip(run_dirs, run_ids):
        for p in find_plots(d):
            try:
                data = base64.b64encode(p.read_bytes()).decode("ascii")
            except OSError as exc:
                raise LexibenchError(f"cannot read plot {p}: {exc.strerror or exc}") from None
            name = p.relative_to(d).as_posix()
            label = f"{name}" if len(run_dirs) == 1 else f"{rid}: {name}"
            figs.append(f'<figure><img alt="{_e(name)}" src="data:image/png;base64,{data}">'
                        f"<figcaption>{_e(label)}</figcaption></figure>")
    if not figs:
        return ""
    return '<h2 id="plots">Plots</h2>\n<div class="plots">' + "\n".join(figs) + "</div>"


def _kv(rows: Sequence[tuple[str, Any]]) -> str:
    out = ['<table class="kv">']
    for k, v in rows:
        if isinstance(v, (dict, list)):
            v = json.dumps(v, sort_keys=True, default=str)
        out.append(f"<tr><th>{_e(k)}</th><td>{_e('-' if v in (None, '') else v)}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


def _provenance_section(manifests: dict[str, dict[str, Any]]) -> str:
    parts = ['<h2 id="provenance">Provenance</h2>']
    for rid, m in manifests.items():
        cfg = m.get("config", {})
        suite = cfg.get("suite", {})
        env = m.get("environment", {}) or {}
        rows = [("run id", rid), ("status", m.get("status")), ("started", m.get("started_at")),
                ("finished", m.get("finished_at")), ("resumed", m.get("resumed_at")),
                ("episodes", f"{m.get('completed')}/{m.get('planned')}"), ("config digest", m.get("config_digest")),
                ("suite", suite.get("name")), ("suite digest", cfg.get("suite_digest")),
                ("tasks", cfg.get("tasks") or [t.get("name") for t in suite.get("tasks", [])]),
                ("seeds", cfg.get("seeds")), ("episodes per task and seed", cfg.get("episodes")),
                ("simulator", cfg.get("simulator")), ("simulator options", cfg.get("simulator_options")),
                ("arms", [{k: v for k, v in a.items() if v not in (None, {}, "")} for a in cfg.get("arms", [])]),
                ("workers", m.get("workers"))]
        rows += [(f"environment: {k}", v) for k, v in env.items()]
        rows += [("plugins", [f"{p.get('name')} {p.get('version') or ''}".strip() for p in m.get("plugins", [])])]
        summary = (f"Run {_e(rid)}: {_e(m.get('status'))}, {_e(m.get('completed'))}/{_e(m.get('planned'))} episodes, "
                   f"git {_e(env.get('git') or '-')}, config {_e(str(m.get('config_digest') or '-')[:12])}")
        parts.append(f"<details class=\"run\"><summary>{summary}</summary>")
        parts.append(_kv(rows))
        parts.append("<details><summary>manifest.json</summary><pre>"
                     + _e(json.dumps(m, indent=2, default=str)) + "</pre></details></details>")
    return "\n".join(parts)


# ----------------------------------------------------------------------------- episodes

def _decision_log(steps: Sequence[dict[str, Any]]) -> str:
    """Per keyframe: status, subtask, atomic action and the monitor's decision (where the policy
    declared them, :data:`lexibench.interfaces.SUBTASK_INFO` / ``MONITOR_INFO``)."""
    if not any(s.get("info") for s in steps):
        return ""
    rows = []
    for i, s in enumerate(steps, start=1):
        info = s.get("info") or {}
        sub = info.get(SUBTASK_INFO) if isinstance(info.get(SUBTASK_INFO), dict) else {}
        mon = info.get(MONITOR_INFO) if isinstance(info.get(MONITOR_INFO), dict) else {}
        other = {k: v for k, v in info.items() if k not in (SUBTASK_INFO, MONITOR_INFO)}
        rows.append("<tr>" + "".join(f"<td>{_e(v)}</td>" for v in (
            i, s.get("status", "-"),
            "-" if not sub else f"{sub.get('index', '-')}: {sub.get('instruction', '-')}",
            sub.get("action") or "-", mon.get("decision") or "-", mon.get("reason") or "-",
            mon.get("trigger") or "-", json.dumps(other, sort_keys=True, default=str) if other else "-")) + "</tr>")
    return ('<details class="log"><summary>decision log</summary><table class="log"><thead><tr>'
            "<th>keyframe</th><th>status</th><th>subtask</th><th>action</th><th>monitor</th><th>reason</th>"
            "<th>trigger</th><th>other info</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table></details>")


def _episodes_section(run_dirs: Sequence[Path], tables: Tables, out_dir: Path) -> str:
    labels = {(m.run, m.arm): m.label for m in tables.results.methods}
    per_task: dict[str, list[tuple[str, Path, dict[str, Any]]]] = {}
    for path, manifest, records in iter_runs([str(d) for d in run_dirs]):
        rid = manifest.get("run_id", path.name)
        for r in records:
            per_task.setdefault(r["task"], []).append((labels.get((rid, r["arm"]), r["arm"]), path, r))
    order = list(dict.fromkeys(tables.per_task.task)) + sorted(set(per_task) - set(tables.per_task.task))
    parts = ['<h2 id="episodes">Episodes</h2>',
             "<p>Every episode per task: outcome, failure reason, video (where recorded) and decision log.</p>"]
    header = ["Method", "Seed", "Episode", "Env seed", "Outcome", "Reason", "Keyframes", "Wall time (s)", "Video",
              "Decision log"]
    for task in order:
        eps = sorted(per_task.get(task, []), key=lambda t: (t[0], t[2]["seed"], t[2]["episode"]))
        body = []
        for label, run_path, r in eps:
            ok = bool(r.get("success"))
            video = ""
            if r.get("video"):
                target = Path(run_path) / r["video"]
                rel = Path(os.path.relpath(target.resolve(), out_dir.resolve())).as_posix()
                video = (f'<video class="rollout" controls preload="metadata" width="384" src="{_e(rel)}"></video>'
                         + ("" if target.exists() else ' <span class="missing">file missing</span>'))
            elif r.get("video_error"):
                video = f'<span class="missing">{_e(r["video_error"])}</span>'
            reason = r.get("reason") or "-"
            if r.get("error"):
                reason = f"{reason}: {r['error']}"
            body.append([_row([
                _cell(label, sort=label, cls="name"), _cell(r.get("seed"), r.get("seed")),
                _cell(r.get("episode"), r.get("episode")), _cell(r.get("env_seed"), r.get("env_seed")),
                _cell("success" if ok else "failure", sort=int(ok), cls="ok" if ok else "fail"),
                _cell(reason, sort=reason), _cell(r.get("keyframes"), r.get("keyframes")),
                _cell(f"{float(r.get('wall_time_s') or 0.0):.2f}", r.get("wall_time_s")),
                _cell(video, sort=int(bool(video)), raw_html=True),
                _cell(_decision_log(r.get("steps") or []) or "-", sort="", raw_html=True),
            ])])
        n_ok = sum(bool(t[2].get("success")) for t in eps)
        parts.append(f'<h3 id="task-{column_key(task)}">{_e(task)} <small>({n_ok}/{len(eps)} succeeded)</small></h3>')
        parts.append(_table(f"episodes-{column_key(task)}", header, body))
    return "\n".join(parts)


# ----------------------------------------------------------------------------- page

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:1.5em auto;max-width:1400px;
 padding:0 1em;color:#1d1d1f;background:#fff}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}
nav a{margin-right:1em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.9em}
th,td{border:1px solid #d8d8d8;padding:.3em .6em;text-align:left;vertical-align:top}
thead th{background:#f2f2f5;cursor:pointer;user-select:none;white-space:nowrap}
thead th:hover{background:#e4e4ea}
th.asc::after{content:" \\25B2";font-size:.7em}th.desc::after{content:" \\25BC";font-size:.7em}
tr.gain td{color:#555;font-size:.92em;background:#fafafa}tr.gain td.name{padding-left:1.6em}
tfoot td{font-weight:600;background:#f7f7f9}
td.ok{color:#137333;font-weight:600}td.fail{color:#b3261e;font-weight:600}
table.kv th{background:#f7f7f9;text-align:right;cursor:default;white-space:nowrap}
table.kv td{font-family:ui-monospace,monospace;font-size:.9em;word-break:break-all}
table.log{font-size:.85em;margin:.3em 0}table.log th{cursor:default}
.plots{display:flex;flex-wrap:wrap;gap:1em}figure{margin:0;border:1px solid #ddd;padding:.5em;max-width:48%}
figure img{max-width:100%}figcaption{font-family:ui-monospace,monospace;font-size:.85em;color:#444}
pre{background:#f7f7f9;padding:.8em;overflow:auto;max-height:30em;font-size:.8em}
details.run{margin:.5em 0}details.run>summary{font-weight:600;cursor:pointer}
.missing{color:#b3261e}small{color:#666;font-weight:normal}
"""

_JS = r"""
(function(){
function key(td){
  if(!td) return {n:NaN,s:""};
  var v=td.getAttribute("data-sort"); var s=(v===null?td.textContent:v).trim();
  var n=(v!==null&&v!==""&&!isNaN(Number(v)))?Number(v):NaN;
  return {n:n,s:s.toLowerCase()};
}
function cmp(a,b){
  var an=!isNaN(a.n), bn=!isNaN(b.n);
  if(an&&bn) return a.n-b.n;
  if(an!==bn) return an?-1:1;
  var ad=(a.s===""||a.s==="-"), bd=(b.s===""||b.s==="-");
  if(ad!==bd) return ad?1:-1;
  return a.s<b.s?-1:(a.s>b.s?1:0);
}
function sortTable(table,col,desc){
  var ths=table.tHead.rows[0].cells; var idx=-1;
  for(var i=0;i<ths.length;i++){ths[i].classList.remove("asc","desc"); if(ths[i].getAttribute("data-key")===col) idx=i;}
  if(idx<0) return false;
  ths[idx].classList.add(desc?"desc":"asc");
  var grouped=table.tBodies.length>1, units=[];
  if(grouped){for(var b=0;b<table.tBodies.length;b++) units.push(table.tBodies[b]);}
  else if(table.tBodies.length){var rs=table.tBodies[0].rows; for(var r=0;r<rs.length;r++) units.push(rs[r]);}
  var rows=units.map(function(u,i){var tr=grouped?u.rows[0]:u; return {u:u,k:key(tr.cells[idx]),i:i};});
  rows.sort(function(a,b){var c=cmp(a.k,b.k); if(desc) c=-c; return c||a.i-b.i;});
  var parent=grouped?table:table.tBodies[0], anchor=grouped?table.tFoot:null;
  rows.forEach(function(r){parent.insertBefore(r.u,anchor);});
  table.setAttribute("data-sorted",col+(desc?":desc":":asc"));
  return true;
}
function fromHash(){
  var m=/(?:^#|&)sort=([^&]*)/.exec(location.hash); if(!m) return;
  decodeURIComponent(m[1]).split(",").forEach(function(spec){
    var p=spec.split(":"), desc=false;
    if(p.length&&p[p.length-1]==="desc"){desc=true;p.pop();} else if(p.length&&p[p.length-1]==="asc"){p.pop();}
    var tables=document.querySelectorAll("table.sortable");
    if(p.length>=2){var t=document.getElementById(p[0]); if(t) clickSort(t,p.slice(1).join(":"),desc); return;}
    for(var i=0;i<tables.length;i++) clickSort(tables[i],p[0],desc);
  });
}
// sorts through the header's own click handler, as a reader's clicks do
function clickSort(table,col,desc){
  var th=table.querySelector('thead th[data-key="'+col+'"]'); if(!th) return;
  th.classList.remove("asc","desc");
  th.click(); if(desc) th.click();
}
document.querySelectorAll("table.sortable thead th").forEach(function(th){
  th.addEventListener("click",function(){
    var table=th.closest("table"), col=th.getAttribute("data-key");
    sortTable(table,col,th.classList.contains("asc"));
  });
});
document.querySelectorAll("video.rollout").forEach(function(v){
  v.addEventListener("loadedmetadata",function(){v.setAttribute("data-ready",v.videoWidth+"x"+v.videoHeight);});
  v.addEventListener("error",function(){v.setAttribute("data-error",String(v.error&&v.error.code));});
});
fromHash();
window.addEventListener("hashchange",fromHash);
})();
"""


def build_report(runs: Sequence[str], output: str | os.PathLike, baseline: str | None = None,
                 title: str | None = None, warn: Callable[[str], None] | None = None) -> str:
    """The HTML page of ``runs`` as it will be written to ``output`` (video paths are relative to it);
    ``warn`` gets a line for each run holding records outside its plan (left out of the page)."""
    if not runs:
        raise LexibenchError("give at least one run directory")
    run_dirs = [Path(r) for r in runs]
    tables = build_tables([str(d) for d in run_dirs], baseline)
    warnings = tables.results.warnings()
    for line in warnings:
        if warn is not None:
            warn(line)
    out_dir = Path(output).resolve().parent
    run_ids = list(tables.results.manifests)
    title = title or "lexibench report: " + ", ".join(run_ids)
    sections = [s for s in (
        _main_section(tables), _per_task_section(tables), _ablation_section(tables),
        _plots_section(run_dirs, run_ids), _provenance_section(tables.results.manifests),
        _episodes_section(run_dirs, tables, out_dir),
    ) if s]
    nav = "".join(f'<a href="#{a}">{t}</a>' for a, t in (
        ("main", "Main table"), ("per-task", "Per-task"), ("ablation", "Ablation"), ("plots", "Plots"),
        ("provenance", "Provenance"), ("episodes", "Episodes")) if f'id="{a}"' in "".join(sections))
    n_eps = len(tables.results.records)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{_e(title)}</title>"
            f"<style>{_CSS}</style></head><body>\n<h1>{_e(title)}</h1>\n"
            f"<p>{n_eps} episodes, {len(tables.results.methods)} method(s). Click a column header to sort.</p>\n"
            + "".join(f'<p class="warning"><strong>{_e(w)}</strong></p>\n' for w in warnings) +
            f"<nav>{nav}</nav>\n" + "\n".join(sections) + f"\n<script>{_JS}</script>\n</body></html>\n")


def write_report(runs: Sequence[str], output: str | os.PathLike, baseline: str | None = None,
                 warn: Callable[[str], None] | None = None) -> Path:
    """Build the page and write it atomically to ``output``."""
    from .report import write_output

    out = Path(output)
    if out.exists() and out.is_dir():
        raise LexibenchError(f"{out} is a directory; give a file name, e.g. {out / 'report.html'}")
    if not out.parent.exists():
        raise LexibenchError(f"cannot write {out}: directory {out.parent} does not exist")
    write_output(build_report(runs, out, baseline, warn=warn), str(out))
    return out
