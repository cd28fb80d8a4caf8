% The Octave MEX functions against the CLI's files on the same recordings
% (issue 12). Run by ctest: octave-cli --norc --no-gui test_mrsusp.m with
% MRSUSP_CLI (the mrsusp binary) and MRSUSP_MEX (the MEX folder) set, from
% the project root. Any failed check is an error: exit status 1.
1;

function check(cond, what)
  if ~cond
    error('test_mrsusp:failed', 'FAILED: %s', what);
  end
  printf('ok: %s\n', what);
end

function run_cli(varargin)
  cmd = [getenv('MRSUSP_CLI') sprintf(' %s', varargin{:})];
  [status, out] = system([cmd ' 2>&1']);
  if status ~= 0
    error('test_mrsusp:cli', '%s: %s', cmd, out);
  end
end

% frf.csv: its header names and the numbers (17 digits: the doubles).
function [names, data] = read_frf(path)
  f = fopen(path, 'r');
  nhead = 0;
  line = fgetl(f);
  while ischar(line) && line(1) == '#'
    nhead = nhead + 1;
    line = fgetl(f);
  end
  fclose(f);
  names = strsplit(line, ',');
  data = dlmread(path, ',', nhead + 1, 0);
end

function c = col(names, data, name)
  j = find(strcmp(names, name));
  if isempty(j)
    error('test_mrsusp:frf', 'no column %s', name);
  end
  c = data(:, j);
end

% fn() raises an error with identifier id and a message holding every parts{i}.
function expect_error(fn, id, parts, what)
  try
    fn();
  catch err
    ok = strcmp(err.identifier, id);
    for i = 1:numel(parts)
      ok = ok && ~isempty(strfind(err.message, parts{i}));
    end
    if ~ok
      printf('  got %s: %s\n', err.identifier, err.message);
    end
    check(ok, what);
    return;
  end
  check(false, [what ' (no error)']);
end

addpath(getenv('MRSUSP_MEX'));
tmp = tempname();
mkdir(tmp);
confirm_recursive_rmdir(false);

% --- mrsusp_simulate equals the CLI's simulate, bit for bit --------------------------
rec_file = fullfile(tmp, 'rec.mat');
run_cli('simulate', '--protocol', 'hold', '--hold', '12', '--settle', '2', '--fs', '2000', ...
        '--seed', '3', '-o', rec_file);
ref = mrsusp_read(rec_file);
sim = mrsusp_simulate('protocol', 'hold', 'hold', 12, 'settle', 2, 'fs', 2000, 'seed', 3);
check(sim.fs == 2000 && ref.fs == 2000, 'fs');
check(isequal(sim.names, ref.names), 'the same channels in the same order');
ok = true;
for i = 1:numel(ref.names)
  f = ref.names{i};
  ok = ok && isequal(sim.(f), ref.(f));
end
check(ok, 'every channel equal to the CLI''s');
check(strcmp(ref.units.a_sf, 'm/s^2') && strcmp(ref.units.F_sa_fr, 'N'), 'units');
check(strcmp(ref.metadata.seed, '3'), 'metadata');
opts = struct('protocol', 'hold', 'hold', 12, 'settle', 2, 'fs', 2000, 'seed', 3);
check(isequal(mrsusp_simulate(opts).a_sf, sim.a_sf), 'options as one struct');
heavy = mrsusp_simulate('protocol', 'hold', 'hold', 12, 'settle', 2, 'fs', 2000, 'seed', 3, ...
                        'set', struct('m_s', 460));
check(~isequal(heavy.a_sf, sim.a_sf), 'set: a struct of parameter overrides takes effect');

% --- mrsusp_identify equals the CLI's identify ----------------------------------------------
run_cli('identify', rec_file, '--window-length', '10', '--no-figures', '-o', fullfile(tmp, 'id'));
[names, data] = read_frf(fullfile(tmp, 'id', 'frf.csv'));
res = mrsusp_identify(rec_file, 'window_length', 10);
check(isequal(size(res.H), [numel(res.f_hz) 1 2]), 'H is frequency x output x input');
check(isequal(res.f_hz, col(names, data, 'f_Hz')), 'f_hz');
check(isequal(real(res.H(:, 1, 1)), col(names, data, 'reH_F_mr_fr')) && ...
      isequal(imag(res.H(:, 1, 2)), col(names, data, 'imH_F_mr_fl')), 'H equal to frf.csv''s');
check(isequal(res.coherence, col(names, data, 'coherence')), 'coherence equal to frf.csv''s');
check(isequal(res.valid, col(names, data, 'valid') == 1), 'valid');
check(isequal(res.inputs, {'F_mr_fr', 'F_mr_fl'}) && isequal(res.outputs, {'a_sf'}), 'channel names');
check(isequal(res.output_units, {'m/s^2'}), 'units of the outputs');
cli_summary = jsondecode(fileread(fullfile(tmp, 'id', 'summary.json')));
check(res.summary.max_abs_h.F_mr_fr.abs_h == cli_summary.max_abs_h.F_mr_fr.abs_h, ...
      'summary: the CLI''s max |H|');
check(isequal(res.summary.coherence, cli_summary.coherence), 'summary: the CLI''s coherence');
mem = mrsusp_identify(sim, 'window_length', 10);
check(isequal(mem.H, res.H), 'a recording in memory gives what its file gives');

% --- the F-16 data: three outputs in one run -------------------------------------------------
f16 = fullfile('..', 'shared', 'data', 'f16-gvt', 'F16Data_FullMSine_Level1.csv');
run_cli('identify', f16, '--inputs', 'Force', '--outputs', 'Acceleration1,Acceleration2,Acceleration3', ...
        '--f0', 'none', '--window-length', 'all', '--no-figures', '-o', fullfile(tmp, 'f16'));
[names, data] = read_frf(fullfile(tmp, 'f16', 'frf.csv'));
acc = {'Acceleration1', 'Acceleration2', 'Acceleration3'};
r3 = mrsusp_identify(f16, 'inputs', 'Force', 'outputs', acc, 'f0', 'none', 'window_length', 'all');
% (nf x 3 x 1: MATLAB and Octave drop the trailing singleton dimension)
check(isequal(size(r3.H), [numel(r3.f_hz) 3]), 'three outputs: H is nf x 3 x 1');
ok = true;
for o = 1:3
  s = ['Force_to_' acc{o}];
  ok = ok && isequal(real(r3.H(:, o)), col(names, data, ['reH_' s])) && ...
       isequal(imag(r3.H(:, o)), col(names, data, ['imH_' s])) && ...
       isequal(r3.coherence(:, o), col(names, data, ['coherence_' acc{o}]));
  one = mrsusp_identify(f16, 'inputs', 'Force', 'output', acc{o}, 'f0', 'none', 'window_length', 'all');
  ok = ok && isequal(one.H(:, 1, 1), r3.H(:, o, 1));
end
check(ok, 'each output equal to frf.csv and to its own one-output run');
check(isequal(r3.output_units, {'', '', ''}), 'no units where the file states none');

% --- errors: the library's messages, the status as identifier ---------------------------------
try
  mrsusp_simulate('hold', -1);
  check(false, 'a negative hold is refused');
catch err
  check(strcmp(err.identifier, 'mrsusp:EINVAL') && ~isempty(strfind(err.message, 't_hold')), ...
        'a negative hold: mrsusp:EINVAL naming t_hold');
end
try
  mrsusp_identify(rec_file, 'outputs', {'a_sf', 'nothing'});
  check(false, 'a missing output is refused');
catch err
  check(strcmp(err.identifier, 'mrsusp:ENOTFOUND') && ~isempty(strfind(err.message, 'nothing')), ...
        'a missing output: mrsusp:ENOTFOUND naming it');
end
try
  mrsusp_identify(rec_file, 'bogus', 1);
  check(false, 'an unknown option is refused');
catch err
  check(~isempty(strfind(err.message, 'bogus')), 'an unknown option is named');
end
try
  mrsusp_read(fullfile(tmp, 'missing.csv'));
  check(false, 'a missing file is refused');
catch err
  check(~isempty(strfind(err.message, 'missing.csv')), 'a missing file is named');
end

% --- help: the M-file beside each MEX file documents it; calls go to the MEX file -----------
for fn = {'mrsusp_identify', 'mrsusp_read', 'mrsusp_simulate'}
  f = fn{1};
  try
    txt = evalc(['help ' f]);
  catch err
    txt = err.message;
  end
  check(~isempty(strfind(txt, [f '('])) && ~isempty(strfind(txt, 'mrsusp:<status>')) && ...
        isempty(strfind(txt, 'not documented')), ['help ' f ': its usage']);
  check(exist(f) == 3, [f ' calls the MEX file, not its help M-file']);
end

% --- a recording in memory: one struct, real vectors, fs (or the option fs) -----------------
plain = rmfield(sim, {'fs', 'units', 'names', 'source'});
with_fs = mrsusp_identify(setfield(plain, 'fs', 2000), 'window_length', 10);
check(isequal(mrsusp_identify(plain, 'fs', 2000, 'window_length', 10).H, with_fs.H), ...
      'a struct without fs takes the option fs');
expect_error(@() mrsusp_identify(plain, 'window_length', 10), 'mrsusp:EINVAL', ...
             {'no sample rate', 'fs'}, 'no fs at all: named');
expect_error(@() mrsusp_identify(sim, 'fs', 1000, 'window_length', 10), 'mrsusp:EINVAL', ...
             {'fs: 1000 Hz', '2000 Hz'}, 'an fs option against the recording''s fs: refused');
expect_error(@() mrsusp_identify([sim sim], 'window_length', 10), 'mrsusp:EINVAL', ...
             {'one struct', '1x2 struct'}, 'a struct array as the recording: refused');
bad = sim;
bad.a_sf = [bad.a_sf bad.a_sf];
expect_error(@() mrsusp_identify(bad, 'window_length', 10), 'mrsusp:EINVAL', ...
             {'channel ''a_sf''', 'real vector', '24000x2'}, 'a matrix channel: named');
bad = sim;
bad.a_sf = complex(bad.a_sf, 1);
expect_error(@() mrsusp_identify(bad, 'window_length', 10), 'mrsusp:EINVAL', ...
             {'channel ''a_sf''', 'complex'}, 'a complex channel: refused, named');
bad = sim;
bad.fs = [2000 2000];
expect_error(@() mrsusp_identify(bad, 'window_length', 10), 'mrsusp:EINVAL', ...
             {'fs', 'one number', '1x2'}, 'a vector fs: refused');

% --- one value for an option of one value; lists where the option takes them ----------------
expect_error(@() mrsusp_identify(rec_file, 'window_length', [5 8]), 'mrsusp:EINVAL', ...
             {'window_length: takes one value', '1x2 double'}, 'window_length [5 8]: refused');
expect_error(@() mrsusp_identify(rec_file, 'f0', {'none'}), 'mrsusp:EINVAL', ...
             {'f0: takes one value', 'cell'}, 'f0 {''none''}: refused');
expect_error(@() mrsusp_simulate(struct('hold', {12, 13})), 'mrsusp:EINVAL', ...
             {'one struct', '1x2 struct'}, 'a struct array of options: refused');
expect_error(@() mrsusp_simulate('hold', 12, 'set', struct('m_s', {460, 470})), 'mrsusp:EINVAL', ...
             {'set', '1x2 struct'}, 'set: a struct array refused');
expect_error(@() mrsusp_read(rec_file, 'split_matrix', [1 1]), 'mrsusp:EINVAL', ...
             {'split_matrix', 'true or false'}, 'split_matrix [1 1]: refused');
lists = mrsusp_identify(rec_file, 'window_length', 10, 'band', [2 20], ...
                        'inputs', {'F_mr_fr', 'F_mr_fl'}, 'outputs', {'a_sf'});
check(isequal(lists.H, res.H) && isequal(lists.summary.coherence.band_hz(:), [2; 20]), ...
      'list options take vectors and cells');

% --- messages name the options as written here ----------------------------------------------
expect_error(@() mrsusp_identify(rec_file, 'window_length', 'abc'), 'mrsusp:EINVAL', ...
             {'window_length: ', 'abc'}, 'a bad value: the option named window_length');
try
  mrsusp_identify(rec_file, 'window_length', 'abc');
catch err
  check(isempty(strfind(err.message, '--')), 'no CLI spelling (--window-length) in the message');
end
expect_error(@() mrsusp_identify(rec_file, 'help', true), 'mrsusp:EINVAL', ...
             {'help', '''mrsusp identify --help'''}, 'help: no option; the CLI command as it is');
try
  mrsusp_simulate('o', fullfile(tmp, 'x.mat'));
  check(false, 'simulate refuses o');
catch err
  check(~isempty(strfind(err.message, ': o: the recording is returned')) && ...
        isempty(strfind(err.message, '-o')), 'simulate''s -o named o, as written here');
end

rmdir(tmp, 's');
printf('test_mrsusp: all passed\n');
