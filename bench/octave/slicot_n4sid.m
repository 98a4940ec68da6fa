% SLICOT's subspace identification through Octave's control package, on the
% benchmark's 20-state task (bench/bench_classical.py writes the data).
%
%   octave-cli --no-gui bench/octave/slicot_n4sid.m DATA.csv OUT.json
%
% DATA.csv: columns u1 u2 y1 y2, dt = 0.01 s. Fits n4sid (IB01AD/IB01BD,
% N4SID method) and moesp (MOESP method) with order 20 and 21 block rows
% (SLICOT needs more block rows than states),
% times each as the best of 15 runs, and writes the timings, the poles and the
% frequency response at a few frequencies with the Octave and control versions.
pkg load control
args = argv();
M = dlmread(args{1}, ',', 1, 0);
u = M(:, 1:2);
y = M(:, 3:4);
dat = iddata(y, u, 0.01);
freqs = [0.5, 2.0, 5.0, 12.0, 30.0];
out = struct();
out.octave = OCTAVE_VERSION;
v = ver('control');
out.control = v.Version;
methods = {'n4sid', 'moesp'};
for k = 1:numel(methods)
  fn = str2func(methods{k});
  best = inf;
  for r = 1:15
    t0 = tic;
    sys = fn(dat, 20, 's', 21);
    best = min(best, toc(t0));
  end
  [A, B, C, D] = ssdata(sys);
  z = exp(2i * pi * freqs * 0.01);
  G = zeros(numel(freqs), 2, 2);
  for f = 1:numel(freqs)
    G(f, :, :) = C * ((z(f) * eye(20) - A) \ B) + D;
  end
  r = struct();
  r.seconds = best;
  p = eig(A);
  r.poles_real = real(p).';
  r.poles_imag = imag(p).';
  r.frf_real = real(G(:)).';
  r.frf_imag = imag(G(:)).';
  out.(methods{k}) = r;
end
out.freqs = freqs;
fid = fopen(args{2}, 'w');
fprintf(fid, '%s\n', jsonencode(out));
fclose(fid);
