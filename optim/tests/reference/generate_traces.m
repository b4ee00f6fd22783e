1;  % GNU Octave script: reference traces of minimize.m and Netlab's scg.m (see PROVENANCE.md).
%
% Usage (from optim/tests/reference, with the two originals in SRC and the reference BLAS):
%   LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/blas:/usr/lib/x86_64-linux-gnu/lapack \
%     octave-cli -q generate_traces.m SRC
%
% Writes, for every run NAME, NAME.evals.csv (every call of the objective, in order: which
% call, f at that point, the point) and NAME.trace.csv (the optimiser's own value log), and
% runs.csv (one line per run: its settings and the counters the optimiser returned).
%
% The objectives are written with scalar loops in exactly the operation order of their Rust
% twins in optim/tests/reference_traces.rs, so that both sides evaluate them to the same bits.

args = argv();
if numel(args) < 1
  error('usage: octave-cli -q generate_traces.m DIR_WITH_MINIMIZE_AND_SCG');
end
addpath(args{1});
% Netlab's scg.m calls MATLAB's fcnchk, which Octave 7 lacks: an identity stand-in.
shim = tempname(); mkdir(shim);
fid = fopen(fullfile(shim, 'fcnchk.m'), 'w');
fprintf(fid, 'function f = fcnchk(f, varargin)\nend\n');
fclose(fid);
addpath(shim);

function [f, g] = rosenbrock(x)
  % Extended Rosenbrock, pairs (x(2k-1), x(2k)); the order of operations of tests/common.
  n = numel(x); f = 0; g = zeros(n, 1);
  for k = 1:n/2
    i = 2*k - 1; j = 2*k;
    a = 1 - x(i); b = x(j) - x(i)*x(i);
    g(i) = -2*a - 400*x(i)*b;
    g(j) = 200*b;
    f = f + (a*a + 100*b*b);
  end
end

function [f, g] = chained_rosenbrock(x)
  % Chained Rosenbrock: sum over i of 100 (x(i+1) - x(i)^2)^2 + (1 - x(i))^2.
  n = numel(x); f = 0; g = zeros(n, 1);
  for i = 1:n-1
    a = 1 - x(i); b = x(i+1) - x(i)*x(i);
    g(i) = g(i) + (-2*a - 400*x(i)*b);
    g(i+1) = g(i+1) + 200*b;
    f = f + (a*a + 100*b*b);
  end
end

function [f, g] = huber_with_nan(x)
  % sqrt(1 + sum_i i (x(i) - 1)^2), NaN (value and gradient) where x(1) > 2.
  n = numel(x);
  if x(1) > 2, f = NaN; g = NaN(n, 1); return; end
  r2 = 0;
  for i = 1:n, r2 = r2 + i*(x(i) - 1)*(x(i) - 1); end
  f = sqrt(1 + r2); g = zeros(n, 1);
  for i = 1:n, g(i) = i*(x(i) - 1)/f; end
end

function [f, g] = wavy(x)
  % A bowl with ripples: sum_i x(i)^2 + 3 (1 - cos(3 x(i))), many local minima.
  n = numel(x); f = 0; g = zeros(n, 1);
  for i = 1:n
    c = cos(3*x(i));
    f = f + (x(i)*x(i) + 3*(1 - c));
    g(i) = 2*x(i) + 9*sin(3*x(i));
  end
end

function [X, Y] = gp_data()
  X = [-2.1; -1.3; -0.6; 0.1; 0.8; 1.4; 2.2; 2.9];
  Y = [-0.86; -0.97; -0.52; 0.13; 0.69; 1.01; 0.78; 0.21];
end

function [f, g] = gp_nlml(t)
  % Negative log marginal likelihood of a zero-mean GP with k(a, b) = sf2 exp(-(a-b)^2/(2 ell2))
  % plus sn2 on the diagonal, in t = (log ell, log sf, log sn); Cholesky by hand.
  [X, Y] = gp_data(); n = numel(X);
  ell2 = exp(2*t(1)); sf2 = exp(2*t(2)); sn2 = exp(2*t(3));
  K = zeros(n); Q = zeros(n); E = zeros(n);
  for i = 1:n
    for j = 1:n
      r = X(i) - X(j);
      Q(i, j) = r*r/ell2;
      E(i, j) = sf2*exp(-0.5*Q(i, j));
      K(i, j) = E(i, j);
    end
    K(i, i) = K(i, i) + sn2;
  end
  L = zeros(n);
  for j = 1:n
    s = K(j, j);
    for k = 1:j-1, s = s - L(j, k)*L(j, k); end
    L(j, j) = sqrt(s);
    for i = j+1:n
      s = K(i, j);
      for k = 1:j-1, s = s - L(i, k)*L(j, k); end
      L(i, j) = s/L(j, j);
    end
  end
  a = chol_solve(L, Y);
  f = 0;
  for i = 1:n, f = f + Y(i)*a(i); end
  f = 0.5*f;
  for i = 1:n, f = f + log(L(i, i)); end
  f = f + 0.5*n*log(2*pi);
  Kinv = zeros(n);
  for c = 1:n
    e = zeros(n, 1); e(c) = 1;
    Kinv(:, c) = chol_solve(L, e);
  end
  g1 = 0; g2 = 0; g3 = 0;
  for i = 1:n
    for j = 1:n
      w = a(i)*a(j) - Kinv(i, j);
      g1 = g1 + w*(E(i, j)*Q(i, j));
      g2 = g2 + w*(2*E(i, j));
    end
    g3 = g3 + (a(i)*a(i) - Kinv(i, i))*(2*sn2);
  end
  g = [-0.5*g1; -0.5*g2; -0.5*g3];
end

function v = chol_solve(L, b)
  % (L L') v = b by forward then backward substitution.
  n = numel(b); z = zeros(n, 1); v = zeros(n, 1);
  for i = 1:n
    s = b(i);
    for k = 1:i-1, s = s - L(i, k)*z(k); end
    z(i) = s/L(i, i);
  end
  for i = n:-1:1
    s = z(i);
    for k = i+1:n, s = s - L(k, i)*v(k); end
    v(i) = s/L(i, i);
  end
end

% ---- logging wrappers: every call the optimiser makes is recorded -------------------------
function log_call(kind, f, x)
  global CALLS;
  CALLS{end+1} = {kind, f, x(:)'};
end

function [f, g] = logged_fg(x, obj)
  % minimize.m's objective: value and gradient, column vectors.
  [f, g] = obj(x(:));
  log_call('fg', f, x);
end

function f = logged_f(x, obj)
  % scg.m's function: value only (x is a row vector).
  [f, ~] = obj(x(:));
  log_call('f', f, x);
end

function g = logged_g(x, obj)
  % scg.m's gradient (a row vector); f at the same point is logged alongside, unused by scg.m.
  [f, g] = obj(x(:));
  g = g(:)';
  log_call('g', f, x);
end

function s = num(v)
  s = sprintf('%.17g', v);
end

function write_calls(name)
  global CALLS;
  fid = fopen([name '.evals.csv'], 'w');
  n = numel(CALLS{1}{3});
  fprintf(fid, 'call,f');
  for k = 1:n, fprintf(fid, ',x%d', k); end
  fprintf(fid, '\n');
  for c = 1:numel(CALLS)
    fprintf(fid, '%s,%s', CALLS{c}{1}, num(CALLS{c}{2}));
    fprintf(fid, ',%s', arrayfun(@num, CALLS{c}{3}, 'UniformOutput', false){:});
    fprintf(fid, '\n');
  end
  fclose(fid);
end

function run_minimize(name, problem, obj, x0, len, runs)
  global CALLS; CALLS = {};
  out = evalc('[X, fX, i] = minimize(x0, @(x) logged_fg(x, obj), len);');
  % minimize.m prints "<S> <i>;  Value <f>" after every successful line search, where i is
  % its run-length counter (line searches, or evaluations for a negative length) at that time.
  tok = regexp(out, '(\d+);\s+Value', 'tokens');
  counter = cellfun(@(t) str2double(t{1}), tok);
  if numel(counter) ~= numel(fX) - 1, error('%s: %d lines printed for %d values', name, numel(counter), numel(fX)); end
  write_calls(name);
  fid = fopen([name '.trace.csv'], 'w');
  fprintf(fid, 'k,counter,f\n');
  fprintf(fid, '0,%d,%s\n', len(1) < 0, num(fX(1)));
  for k = 2:numel(fX), fprintf(fid, '%d,%d,%s\n', k-1, counter(k-1), num(fX(k))); end
  fclose(fid);
  if numel(len) == 2, red = len(2); else red = 1; end
  fprintf(runs, '%s,minimize,%s,%s,%s,%s,,,%d,,,%d,%s,%s\n', name, problem, ...
          strjoin(arrayfun(@num, x0, 'UniformOutput', false), ' '), num(len(1)), num(red), ...
          i, numel(CALLS), num(fX(end)), strjoin(arrayfun(@num, X, 'UniformOutput', false), ' '));
end

function run_scg(name, problem, obj, x0, niters, tolx, tolf, runs)
  global CALLS; CALLS = {};
  options = zeros(1, 18);
  options(1) = -1; options(2) = tolx; options(3) = tolf; options(14) = niters;
  [x, options, flog, pointlog, scalelog] = scg(@(x) logged_f(x, obj), x0(:)', options, ...
                                               @(x) logged_g(x, obj));
  write_calls(name);
  fid = fopen([name '.trace.csv'], 'w');
  fprintf(fid, 'iteration,f,scale\n');
  for k = 1:numel(flog), fprintf(fid, '%d,%s,%s\n', k, num(flog(k)), num(scalelog(k))); end
  fclose(fid);
  fprintf(runs, '%s,scg,%s,%s,%s,,%s,%s,,%d,%d,%d,%s,%s\n', name, problem, ...
          strjoin(arrayfun(@num, x0, 'UniformOutput', false), ' '), num(niters), num(tolx), ...
          num(tolf), options(10), options(11), numel(CALLS), num(options(8)), ...
          strjoin(arrayfun(@num, x, 'UniformOutput', false), ' '));
end

% ---- the runs -----------------------------------------------------------------------------
runs = fopen('runs.csv', 'w');
fprintf(runs, ['name,optimiser,problem,x0,length_or_iterations,reduction,tol_x,tol_f,', ...
               'counter,fevals,gevals,calls,final_value,final_x\n']);
theta0 = [-0.5; 0.3; -1.8];
run_minimize('minimize_rosenbrock_ls100', 'rosenbrock', @rosenbrock, [-1.2; 1], 100, runs);
run_minimize('minimize_rosenbrock_ev80_red0.5', 'rosenbrock', @rosenbrock, [-1.2; 1], [-80 0.5], runs);
run_minimize('minimize_gp_ls40', 'gp', @gp_nlml, theta0, 40, runs);
run_minimize('minimize_gp_ev60_red2', 'gp', @gp_nlml, theta0, [-60 2], runs);
run_scg('scg_rosenbrock_tol1e-4', 'rosenbrock', @rosenbrock, [-1.2; 1], 500, 1e-4, 1e-4, runs);
run_scg('scg_rosenbrock4_it60', 'rosenbrock', @rosenbrock, [-1.2; 1; -1.2; 1], 60, 0, 0, runs);
run_scg('scg_gp_tol1e-8', 'gp', @gp_nlml, theta0, 200, 1e-8, 1e-8, runs);
run_minimize('minimize_chained6_ls60', 'chained_rosenbrock', @chained_rosenbrock, [-1.2; 1; -1.2; 1; -1.2; 1], 60, runs);
run_minimize('minimize_rosenbrock_ls40_red100', 'rosenbrock', @rosenbrock, [-1.2; 1], [40 100], runs);
run_minimize('minimize_wavy_ls30_red100', 'wavy', @wavy, [2.9; -1.7], [30 100], runs);
run_minimize('minimize_huber_nan_ls30', 'huber_with_nan', @huber_with_nan, [-20; -20; -20], 30, runs);
run_scg('scg_chained6_it150', 'chained_rosenbrock', @chained_rosenbrock, [-1.2; 1; -1.2; 1; -1.2; 1], 150, 0, 0, runs);
run_scg('scg_huber_nan_it30', 'huber_with_nan', @huber_with_nan, [-20; -20; -20], 30, 0, 0, runs);
fclose(runs);
printf('%s\n', version());
