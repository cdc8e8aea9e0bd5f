% Octave side of the vsds peer comparison (tests/bench/peers/run_peers.py starts it once).
% Reads one JSON request per line on stdin and answers one line "@@PEERS <json>" on stdout, so the
% interpreter and `pkg load control` start once and every timing below is in-process (tic/toc around
% the call only). Requests:
%   {"op":"versions"}
%   {"op":"riccati","problem":FILE,"discrete":bool,"budget_s":S,"max_repeats":N}   care/dare (SLICOT)
%   {"op":"lqr","problem":FILE,...}            lqr(A,B,Q,R)
%   {"op":"lqe","problem":FILE,...}            lqe(A,G,C,Qn,Rn) with the dual file {"A","G","C","Qn","Rn"}
%   {"op":"ident","est":FILE,"format":"dat"|"csv","input":[cols],"output":[cols],"order":n,
%    "s":blockrows,"method":"n4sid"|"moesp","sample_time":Ts,"repeats":N}
%   {"op":"step","law":FILE,"steps":N,"repeats":R}  the runtime control law, one period per iteration
pkg load control
crash_dumps_octave_core(false);  % never leave an octave-workspace file in the source tree
more off
page_screen_output(false);

function s = mat_json(X)
  % 17 significant digits so doubles round-trip exactly (jsonencode prints 16).
  X = double(X);
  if isempty(X)
    s = '[]';
    return;
  end
  rows = cell(1, rows_of(X));
  for i = 1:rows_of(X)
    rows{i} = ['[' strjoin(arrayfun(@(v) num_json(v), X(i, :), 'UniformOutput', false), ',') ']'];
  end
  s = ['[' strjoin(rows, ',') ']'];
end

function r = rows_of(X)
  r = size(X, 1);
end

function s = num_json(v)
  if isnan(v) || isinf(v)
    s = 'null';
  else
    s = sprintf('%.17g', v);
  end
end

function reply(fields)
  % fields: cell {name, json-text, ...}
  parts = {};
  for i = 1:2:numel(fields)
    parts{end + 1} = sprintf('"%s":%s', fields{i}, fields{i + 1});
  end
  printf('@@PEERS {%s}\n', strjoin(parts, ','));
  fflush(stdout);
end

function s = str_json(t)
  s = jsonencode(t);
end

function M = field_or(p, name, default)
  if isfield(p, name)
    M = p.(name);
  else
    M = default;
  end
end

function t = time_call(f, budget_s, max_repeats)
  % Median of individual call times; repeats until the time budget is used (at least 5 calls).
  times = [];
  t0 = tic;
  while numel(times) < 5 || (toc(t0) < budget_s && numel(times) < max_repeats)
    s = tic;
    f();
    times(end + 1) = toc(s);
  end
  t = [median(times), min(times), numel(times)];
end

function [A, B, Q, R, S] = load_problem(path)
  p = jsondecode(fileread(path));
  A = p.A;
  Q = p.Q;
  if isfield(p, 'G')
    % G = B R^-1 B' given directly: factor G = B B' (G is symmetric PSD) and use R = I.
    [V, E] = eig((p.G + p.G') / 2);
    e = max(diag(E), 0);
    keep = e > 0;
    B = V(:, keep) * diag(sqrt(e(keep)));
    R = eye(size(B, 2));
  else
    B = reshape(p.B, size(A, 1), []);
    R = p.R;
  end
  S = field_or(p, 'S', zeros(size(B)));
  S = reshape(S, size(B));
end

function op_riccati(req)
  [A, B, Q, R, S] = load_problem(req.problem);
  budget = field_or(req, 'budget_s', 0.5);
  maxr = field_or(req, 'max_repeats', 2000);
  try
    if req.discrete
      f = @() dare(A, B, Q, R, S);
    else
      f = @() care(A, B, Q, R, S);
    end
    [X, ~, K] = f();
    t = time_call(f, budget, maxr);
    reply({'ok', 'true', 'X', mat_json(X), 'K', mat_json(K), 'time_s', num_json(t(1)), ...
           'time_min_s', num_json(t(2)), 'repeats', num_json(t(3))});
  catch err
    reply({'ok', 'false', 'error', str_json(err.message)});
  end
end

function op_lqr(req)
  [A, B, Q, R, S] = load_problem(req.problem);
  try
    f = @() lqr(A, B, Q, R, S);
    [K, X] = f();
    t = time_call(f, field_or(req, 'budget_s', 0.2), field_or(req, 'max_repeats', 2000));
    reply({'ok', 'true', 'K', mat_json(K), 'X', mat_json(X), 'time_s', num_json(t(1)), ...
           'repeats', num_json(t(3))});
  catch err
    reply({'ok', 'false', 'error', str_json(err.message)});
  end
end

function op_lqe(req)
  p = jsondecode(fileread(req.problem));
  C = reshape(p.C, [], size(p.A, 1));
  try
    f = @() lqe(p.A, p.G, C, p.Qn, p.Rn);
    [L, P] = f();
    t = time_call(f, field_or(req, 'budget_s', 0.2), field_or(req, 'max_repeats', 2000));
    reply({'ok', 'true', 'L', mat_json(L), 'P', mat_json(P), 'time_s', num_json(t(1)), ...
           'repeats', num_json(t(3))});
  catch err
    reply({'ok', 'false', 'error', str_json(err.message)});
  end
end

function [u, y] = read_log(path, fmt, in_cols, out_cols)
  if strcmp(fmt, 'dat')
    d = load('-ascii', path);
    u = d(:, in_cols);
    y = d(:, out_cols);
  else
    % CSV with '# key: value' metadata lines and a header row; columns selected by name.
    fid = fopen(path, 'r');
    line = fgetl(fid);
    while ischar(line) && (isempty(line) || line(1) == '#')
      line = fgetl(fid);
    end
    names = strtrim(strsplit(line, ','));
    data = textscan(fid, repmat('%f', 1, numel(names)), 'Delimiter', ',', 'CollectOutput', true, ...
                    'CommentStyle', '#');
    fclose(fid);
    data = data{1};
    u = data(:, cellfun(@(c) find(strcmp(names, c)), in_cols));
    y = data(:, cellfun(@(c) find(strcmp(names, c)), out_cols));
  end
end

function sys = identify_once(req, in_cols, out_cols, s_blocks)
  [u, y] = read_log(req.est, req.format, in_cols, out_cols);
  k = field_or(req, 'decimate', 1);
  Ts = req.sample_time;
  if k > 1
    % Every k-th sample (the logs' content is far below the reduced Nyquist rate); the model is
    % converted back to the log's sample time below so it is scored on the same validation data.
    u = u(1:k:end, :);
    y = y(1:k:end, :);
  end
  dat = iddata(y, u, Ts * k);
  method = str2func(req.method);
  if isempty(s_blocks)
    sys = method(dat, req.order);
  else
    sys = method(dat, req.order, 's', s_blocks);
  end
  if k > 1
    sys = c2d(d2c(sys, 'zoh'), Ts, 'zoh');
  end
end

function op_ident(req)
  in_cols = req.input;
  out_cols = req.output;
  if ~iscell(in_cols) && ischar(in_cols), in_cols = {in_cols}; end
  if ~iscell(out_cols) && ischar(out_cols), out_cols = {out_cols}; end
  s_blocks = req.s;
  note = '';
  try
    sys = identify_once(req, in_cols, out_cols, s_blocks);
  catch err
    % control 3.4's moesp sizes IB01BD's workspace too small for some (order, s) pairs ("parameter
    % number 30 is invalid"): retry with the package's default s and say so in the result.
    if isempty(strfind(err.message, 'XERBLA')) && isempty(strfind(err.message, 'IB01'))
      reply({'ok', 'false', 'error', str_json(err.message)});
      return;
    end
    note = sprintf('s=%d refused by SLICOT (%s); default s used', s_blocks, strtrim(err.message));
    s_blocks = [];
  end
  try
    sys = identify_once(req, in_cols, out_cols, s_blocks);
    times = zeros(1, req.repeats);
    for i = 1:req.repeats
      s = tic;
      identify_once(req, in_cols, out_cols, s_blocks);
      times(i) = toc(s);
    end
    [a, b, c, d] = ssdata(sys);
    reply({'ok', 'true', 'A', mat_json(a), 'B', mat_json(b), 'C', mat_json(c), 'D', mat_json(d), ...
           'time_s', num_json(median(times)), 'time_min_s', num_json(min(times)), ...
           'repeats', num_json(req.repeats), 'note', str_json(note)});
  catch err
    reply({'ok', 'false', 'error', str_json(err.message)});
  end
end

function op_step(req)
  % The runtime's per-period control law, exactly as peers_scipy_server.py::control_law_step does it
  % (see there for the equations); law file written by run_peers.py.
  law = jsondecode(fileread(req.law));
  T = 1 / law.rate_hz;
  % MESO as vsds runs it (observer/meso.h): exact step with a first-order hold of the measurement,
  % n held at its midpoint value, Phi/gamma tabulated on n = 0:1/64:1 (see peers_scipy_server.py).
  tab = law.meso_phi;
  gtab = law.meso_gamma;
  lin2 = law.meso_linear_region_squared_error;
  nint = size(tab, 1) - 1;
  for i = 1:nint + 1
    Phi{i} = reshape(tab(i, :, :), 3, 3);
    Gam{i} = reshape(gtab(i, :), 3, 1);
  end
  names = {'plunge', 'pitch'};
  for k = 1:2
    d = law.dofs.(names{k});
    D{k} = d;
    D{k}.Kx = reshape(d.Kx, 1, []);
    D{k}.L = reshape(d.L, [], 1);
    D{k}.Bd = reshape(d.Bd, [], 1);
    D{k}.C = reshape(d.C, 1, []);
    D{k}.kpoly = reshape(d.stiffness_poly, 1, []);
  end
  n = req.steps;
  tt = (0:n - 1)' * T;
  q_meas = [0.01 * sin(2 * pi * 2.5 * tt), 0.05 * sin(2 * pi * 2.5 * tt + 0.3)];
  f_meas = [2 * sin(2 * pi * 2.5 * tt + 0.1), 0.02 * sin(2 * pi * 2.5 * tt + 0.4)];
  times = zeros(1, req.repeats);
  checksum = 0;
  for rep = 1:req.repeats
    Z = [q_meas(1, :); 0 0; 0 0];
    y_prev = q_meas(1, :);
    for k = 1:2
      st{k}.x = zeros(size(D{k}.Ad, 1), 1); st{k}.xw = 0; st{k}.xf = 0; st{k}.u = 0;
    end
    u_out = [0; 0];
    s = tic;
    for i = 1:n
      % MESO: E = Z - [y_prev; 0; 0]; E <- Phi(n) E + gamma(n) slope; Z = E + [y; 0; 0]
      y2 = q_meas(i, :);
      E = Z;
      E(1, :) = E(1, :) - y_prev;
      slope = (y2 - y_prev) / T;
      e0 = E(1, :);
      if e0 * e0' < lin2
        j = nint - 1; w = 1;
      else
        t = nint / sqrt(e0 * e0' + 1); j = min(max(floor(t), 0), nint - 1); w = t - j;
      end
      r0 = (1 - w) * Phi{j + 1}(1, :) + w * Phi{j + 2}(1, :);
      g0 = (1 - w) * Gam{j + 1}(1) + w * Gam{j + 2}(1);
      em = 0.5 * (e0 + (r0 * E + g0 * slope));
      if em * em' < lin2
        P = Phi{nint + 1}; G = Gam{nint + 1};
      else
        t = nint / sqrt(em * em' + 1); j = min(max(floor(t), 0), nint - 1); w = t - j;
        P = (1 - w) * Phi{j + 1} + w * Phi{j + 2};
        G = (1 - w) * Gam{j + 1} + w * Gam{j + 2};
      end
      Z = P * E + G * slope;
      Z(1, :) = Z(1, :) + y2;
      y_prev = y2;
      z1 = Z(1, :); z2 = Z(2, :);
      for k = 1:2
        d = D{k};
        c = st{k};
        % reference: virtual spring-damper on the observed state
        kq = polyval(fliplr(d.kpoly), z1(k));
        r = d.sign * (d.damping * z2(k) + kq * z1(k));
        y = f_meas(i, k);
        yhat = d.C * c.x;
        innov = y - yhat;
        de = d.Cf * c.xf + d.Kd * innov;
        uc = -d.Kx * c.x - d.Kw * c.xw + d.Kr * r;
        u = uc - de;
        % limits: slew then voltage
        du = max(min(u - c.u, d.slew_v_per_s * T), -d.slew_v_per_s * T);
        u = max(min(c.u + du, d.voltage_max_v), -d.voltage_max_v);
        c.x = d.Ad * c.x + d.Bd * uc + d.L * innov;
        c.xw = c.xw + T * (r - y);
        c.xf = d.Afd * c.xf + d.Bfd * de;
        c.u = u;
        st{k} = c;
        u_out(k) = u;
      end
    end
    times(rep) = toc(s);
    checksum = u_out(1) + u_out(2);
  end
  reply({'ok', 'true', 'time_per_step_s', num_json(median(times) / n), ...
         'time_per_step_min_s', num_json(min(times) / n), 'steps', num_json(n), ...
         'repeats', num_json(req.repeats), 'checksum', num_json(checksum)});
end

function op_versions()
  v = pkg('list', 'control');
  reply({'ok', 'true', 'octave', str_json(OCTAVE_VERSION), 'control', str_json(v{1}.version), ...
         'blas', str_json(version('-blas')), 'lapack', str_json(version('-lapack'))});
end

while true
  line = fgetl(stdin);
  if ~ischar(line)
    break;
  end
  if isempty(strtrim(line))
    continue;
  end
  try
    req = jsondecode(line);
    switch req.op
      case 'versions', op_versions();
      case 'riccati', op_riccati(req);
      case 'lqr', op_lqr(req);
      case 'lqe', op_lqe(req);
      case 'ident', op_ident(req);
      case 'step', op_step(req);
      case 'quit', break;
      otherwise, reply({'ok', 'false', 'error', str_json(['unknown op ' req.op])});
    end
  catch err
    reply({'ok', 'false', 'error', str_json(err.message)});
  end
end
